"""Shared by the Python blob tests: load the decoder under test, repair a corrupted blob."""
import importlib.util
import struct
import zlib


def load_tool(path):
    """tools/carm_blob_dump.py as a module."""
    spec = importlib.util.spec_from_file_location("carm_blob_dump", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def with_crc(b):
    """file_size and CRC recomputed, so that a corruption reaches the field checks."""
    b = bytearray(b)
    struct.pack_into("<I", b, 12, len(b))
    struct.pack_into("<I", b, len(b) - 4, zlib.crc32(bytes(b[:-4])))
    return bytes(b)
