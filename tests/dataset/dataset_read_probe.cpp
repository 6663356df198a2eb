// Reads one dataset the way carm-fit does and exits, so that a test can measure the reader's
// peak memory alone (wait4's ru_maxrss). Usage: dataset_read_probe read|carm-fit FILE.
// Exit 0: read; 1: DatasetError (printed); 2: usage.
#include <cstdio>
#include <cstring>

#include "dataset/dataset.hpp"
#include "dataset_input.hpp"

int main(int argc, char** argv) {
  using namespace carm::fit;
  if (argc != 3 || (std::strcmp(argv[1], "read") != 0 && std::strcmp(argv[1], "carm-fit") != 0)) {
    std::fprintf(stderr, "usage: dataset_read_probe read|carm-fit FILE\n");
    return 2;
  }
  try {
    if (std::strcmp(argv[1], "read") == 0) {
      std::printf("%zu views\n", read_dataset(argv[2]).views.size());
    } else {
      DatasetInput in = read_dataset_input(argv[2]);
      std::printf("%zu views\n", dataset_from_json(*in.json, argv[2]).views.size());
    }
  } catch (const DatasetError& e) {
    std::printf("%s\n", e.what());
    return 1;
  }
  return 0;
}
