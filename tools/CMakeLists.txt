# Command-line front ends, the simulator and the blob decoder.
