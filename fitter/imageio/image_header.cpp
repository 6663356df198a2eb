#include "imageio/image_header.hpp"

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

namespace carm::fit {

namespace {

// The first `n` bytes of a file (fewer when it is shorter) and its size; false when it
// cannot be opened.
bool head_of(const std::string& path, std::size_t n, std::vector<std::uint8_t>* out,
             std::uint64_t* file_size) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return false;
  const std::streamoff size = in.tellg();
  if (size < 0) return false;
  *file_size = std::uint64_t(size);
  in.seekg(0);
  out->assign(std::size_t(std::min<std::uint64_t>(n, *file_size)), 0);
  in.read(reinterpret_cast<char*>(out->data()), std::streamsize(out->size()));
  return bool(in) || in.eof();
}

// A bounded little/big-endian reader over a byte buffer: every read is checked first,
// so an offset from a forged header can never leave the buffer.
struct Cursor {
  const std::vector<std::uint8_t>& b;
  bool big_endian = false;
  bool can_read(std::uint64_t at, std::uint64_t n) const {
    return at <= b.size() && n <= b.size() - at;
  }
  std::uint64_t uint(std::uint64_t at, int n) const {  // caller checked can_read
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) {
      const std::uint64_t byte = b[std::size_t(at) + (big_endian ? i : n - 1 - i)];
      v = v << 8 | byte;
    }
    return v;
  }
};

bool is_vr(std::uint8_t a, std::uint8_t b) {
  static const char* const kVrs[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FL", "FD",
                                     "IS", "LO", "LT", "OB", "OD", "OF", "OL", "OV", "OW",
                                     "PN", "SH", "SL", "SQ", "SS", "ST", "SV", "TM", "UC",
                                     "UI", "UL", "UN", "UR", "US", "UT", "UV"};
  for (const char* v : kVrs)
    if (v[0] == char(a) && v[1] == char(b)) return true;
  return false;
}

bool is_long_vr(std::uint8_t a, std::uint8_t b) {  // 2 reserved bytes + 32-bit length
  static const char* const kLong[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ",
                                      "SV", "UC", "UN", "UR", "UT", "UV"};
  for (const char* v : kLong)
    if (v[0] == char(a) && v[1] == char(b)) return true;
  return false;
}

// A DICOM data set without the 128-byte preamble (some PACS and old consoles write them):
// the first three elements must parse, starting in group 0002 (meta) or 0008 (identifying),
// tags strictly ascending, even defined lengths inside the file. A sequence of undefined
// length ends the walk (its items are not followed) and counts as the last element.
bool looks_like_raw_dicom(const std::vector<std::uint8_t>& b, std::uint64_t file_size) {
  const Cursor c{b};
  if (!c.can_read(0, 8)) return false;
  const std::uint64_t first_group = c.uint(0, 2);
  if (first_group != 0x0002 && first_group != 0x0008) return false;
  const bool explicit_vr = is_vr(b[4], b[5]);
  std::uint64_t at = 0, prev = 0;
  int count = 0;
  while (count < 3) {
    if (!c.can_read(at, 8)) return false;
    const std::uint64_t tag = c.uint(at, 2) << 16 | c.uint(at + 2, 2);
    if (count > 0 && tag <= prev) return false;
    std::uint64_t len = 0, head = 8;
    if (explicit_vr) {
      if (!is_vr(b[at + 4], b[at + 5])) return false;
      if (is_long_vr(b[at + 4], b[at + 5])) {
        if (!c.can_read(at, 12) || b[at + 6] != 0 || b[at + 7] != 0) return false;
        len = c.uint(at + 8, 4);
        head = 12;
      } else {
        len = c.uint(at + 6, 2);
      }
    } else {
      len = c.uint(at + 4, 4);
    }
    ++count;
    if (len == 0xFFFFFFFFu) return count >= 2;  // undefined length: a sequence
    if (len % 2 != 0 || at + head + len > file_size) return false;
    prev = tag;
    at += head + len;
    if (at == file_size) return count >= 2;  // a tiny but well-formed data set
  }
  return true;
}

std::string mpx(std::uint64_t pixels) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f Mpx", double(pixels) / double(1 << 20));
  return buf;
}

[[noreturn]] void bad_header(const std::string& path, const std::string& field,
                             const std::string& what) {
  throw ImageError(path + ": " + field + ": " + what +
                   "; the file is damaged or is not what its header says (export it again)");
}

ImageSize png_size(const std::string& path, const std::vector<std::uint8_t>& b) {
  // Signature (8), then the IHDR chunk: length 13, "IHDR", 13 bytes, CRC-32 of type + data.
  const Cursor c{b, true};
  if (!c.can_read(8, 25)) bad_header(path, "PNG IHDR", "the file ends inside the header");
  if (c.uint(8, 4) != 13 || std::memcmp(&b[12], "IHDR", 4) != 0)
    bad_header(path, "PNG IHDR", "the first chunk is not a 13-byte IHDR");
  const std::uint32_t crc = std::uint32_t(::crc32(0L, &b[12], 17));
  if (crc != c.uint(29, 4)) bad_header(path, "PNG IHDR", "the header checksum (CRC) is wrong");
  ImageSize s;
  s.width = c.uint(16, 4);
  s.height = c.uint(20, 4);
  const unsigned depth = b[24], colour = b[25];
  // PNG's allowed bit depths per colour type (grey, RGB, palette, grey+alpha, RGBA).
  const bool ok_depth =
      (colour == 0 && (depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16)) ||
      (colour == 3 && (depth == 1 || depth == 2 || depth == 4 || depth == 8)) ||
      ((colour == 2 || colour == 4 || colour == 6) && (depth == 8 || depth == 16));
  if (!ok_depth)
    bad_header(path, "PNG IHDR", "bit depth " + std::to_string(depth) + " with colour type " +
                                     std::to_string(colour) + " is not a valid PNG");
  if (b[26] != 0 || b[27] != 0 || b[28] > 1)
    bad_header(path, "PNG IHDR", "unknown compression, filter or interlace method");
  if (s.width > 0x7FFFFFFFu || s.height > 0x7FFFFFFFu)
    bad_header(path, "PNG IHDR width x height", "a side above 2^31 - 1 is not a valid PNG");
  return s;
}

// The bytes of filtered scan lines a PNG of this header inflates to (each row: one filter
// byte + the packed pixels), Adam7's seven passes when interlaced.
std::uint64_t png_raw_bytes(std::uint64_t w, std::uint64_t h, unsigned depth, unsigned colour,
                            bool interlaced) {
  const unsigned channels = colour == 2 ? 3 : colour == 4 ? 2 : colour == 6 ? 4 : 1;
  const std::uint64_t bits = std::uint64_t(depth) * channels;
  auto rows = [&](std::uint64_t pw, std::uint64_t ph) {
    return pw == 0 || ph == 0 ? 0 : ph * (1 + (pw * bits + 7) / 8);
  };
  if (!interlaced) return rows(w, h);
  static const int x0[7] = {0, 4, 0, 2, 0, 1, 0}, y0[7] = {0, 0, 4, 0, 2, 0, 1};
  static const int dx[7] = {8, 8, 4, 4, 2, 2, 1}, dy[7] = {8, 8, 8, 4, 4, 2, 2};
  std::uint64_t n = 0;
  for (int p = 0; p < 7; ++p)
    n += rows(w > std::uint64_t(x0[p]) ? (w - x0[p] + dx[p] - 1) / dx[p] : 0,
              h > std::uint64_t(y0[p]) ? (h - y0[p] + dy[p] - 1) / dy[p] : 0);
  return n;
}

// Every chunk's checksum and the compressed pixel data, inflated through a small buffer and
// counted against the header's size, before libpng sees the file: a damaged PNG is named
// in plain words (libpng would print its own line and OpenCV return nothing).
void check_png_stream(const std::string& path, const std::vector<std::uint8_t>& head) {
  const Cursor h{head, true};
  const std::uint64_t expect =
      png_raw_bytes(h.uint(16, 4), h.uint(20, 4), head[24], head[25], head[28] == 1);
  std::ifstream in(path, std::ios::binary);
  in.seekg(8);
  z_stream z{};
  if (inflateInit(&z) != Z_OK) throw ImageError(path + ": internal: zlib cannot start");
  struct End {
    z_stream* z;
    ~End() { inflateEnd(z); }
  } end{&z};
  std::vector<std::uint8_t> buf(1 << 16), out(1 << 16);
  std::uint64_t at = 8, produced = 0;
  bool idat = false, plte = false, stream_end = false;
  for (;;) {
    std::uint8_t hdr[8];
    if (!in.read(reinterpret_cast<char*>(hdr), 8))
      bad_header(path, "PNG", "the file ends before its IEND chunk (truncated)");
    const std::uint64_t len = std::uint64_t(hdr[0]) << 24 | hdr[1] << 16 | hdr[2] << 8 | hdr[3];
    const std::string type(reinterpret_cast<char*>(hdr + 4), 4);
    const std::string where = "PNG chunk \"" + type + "\" at byte " + std::to_string(at);
    if (len > 0x7FFFFFFFu) bad_header(path, where, "a chunk length above 2^31 - 1");
    if (type == "PLTE") plte = true;
    if (type == "IDAT") {
      if (head[25] == 3 && !plte) bad_header(path, "PNG PLTE", "missing for a palette image");
      idat = true;
    }
    uLong crc = ::crc32(0L, hdr + 4, 4);
    for (std::uint64_t left = len; left > 0;) {
      const std::size_t n = std::size_t(std::min<std::uint64_t>(left, buf.size()));
      if (!in.read(reinterpret_cast<char*>(buf.data()), std::streamsize(n)))
        bad_header(path, where, "the file ends inside the chunk (truncated)");
      crc = ::crc32(crc, buf.data(), uInt(n));
      left -= n;
      if (type != "IDAT" || stream_end) continue;
      z.next_in = buf.data();
      z.avail_in = uInt(n);
      while (z.avail_in > 0 && !stream_end) {
        z.next_out = out.data();
        z.avail_out = uInt(out.size());
        const int rc = inflate(&z, Z_NO_FLUSH);
        if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR)
          bad_header(path, "PNG IDAT", std::string("the compressed pixel data is damaged (") +
                                           (z.msg ? z.msg : "zlib error") + ")");
        produced += out.size() - z.avail_out;
        stream_end = rc == Z_STREAM_END;
        if (produced > expect)
          bad_header(path, "PNG IDAT", "more pixel data than the header's width x height");
      }
    }
    std::uint8_t tail[4];
    if (!in.read(reinterpret_cast<char*>(tail), 4))
      bad_header(path, where, "the file ends inside the chunk (truncated)");
    const std::uint64_t stored = std::uint64_t(tail[0]) << 24 | tail[1] << 16 | tail[2] << 8 | tail[3];
    if (stored != crc) bad_header(path, where, "the chunk checksum (CRC) is wrong");
    at += 12 + len;
    if (type == "IEND") break;
  }
  if (!idat) bad_header(path, "PNG IDAT", "the file holds no pixel data");
  if (!stream_end || produced != expect)
    bad_header(path, "PNG IDAT", "the pixel data is cut short (" + std::to_string(produced) +
                                     " of " + std::to_string(expect) + " bytes)");
}

ImageSize tiff_size(const std::string& path, const std::vector<std::uint8_t>& b,
                    std::uint64_t file_size) {
  const std::string field = "TIFF ImageWidth x ImageLength";
  Cursor c{b, b[0] == 'M'};
  const bool big = c.uint(2, 2) == 43;  // BigTIFF: 8-byte offsets and counts
  std::uint64_t ifd = big ? (c.can_read(8, 8) ? c.uint(8, 8) : 0) : c.uint(4, 4);
  if (ifd < 8 || ifd >= file_size)
    bad_header(path, "TIFF header", "the first image directory lies outside the file");
  // The directory is read from the file itself, bounded: it may lie anywhere.
  std::ifstream in(path, std::ios::binary);
  const std::uint64_t entry = big ? 20 : 12, count_bytes = big ? 8 : 2;
  std::vector<std::uint8_t> dir(std::size_t(std::min<std::uint64_t>(file_size - ifd, count_bytes)));
  in.seekg(std::streamoff(ifd));
  in.read(reinterpret_cast<char*>(dir.data()), std::streamsize(dir.size()));
  Cursor d{dir, c.big_endian};
  if (!in || !d.can_read(0, count_bytes))
    bad_header(path, "TIFF header", "the file ends inside the first image directory");
  const std::uint64_t n = d.uint(0, int(count_bytes));
  if (n == 0 || n > 4096 || ifd + count_bytes + n * entry > file_size)
    bad_header(path, "TIFF header", "the first image directory has " + std::to_string(n) +
                                        " entries, more than the file holds");
  dir.resize(std::size_t(n * entry));
  in.read(reinterpret_cast<char*>(dir.data()), std::streamsize(dir.size()));
  if (!in) bad_header(path, "TIFF header", "the file ends inside the first image directory");
  ImageSize s;
  bool have_w = false, have_h = false;
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::uint64_t at = i * entry;
    const std::uint64_t tag = d.uint(at, 2), type = d.uint(at + 2, 2);
    const std::uint64_t value_at = at + (big ? 12 : 8);
    std::uint64_t v = 0;
    if (type == 3)
      v = d.uint(value_at, 2);  // SHORT
    else if (type == 4)
      v = d.uint(value_at, 4);  // LONG
    else if (type == 16 && big)
      v = d.uint(value_at, 8);  // LONG8
    else if (tag == 256 || tag == 257)
      bad_header(path, field, "the size is stored with TIFF type " + std::to_string(type) +
                                  ", not SHORT or LONG");
    if (tag == 256) s.width = v, have_w = true;
    if (tag == 257) s.height = v, have_h = true;
  }
  if (!have_w || !have_h)
    bad_header(path, field, "the first image directory has no ImageWidth or ImageLength");
  return s;
}

// The first byte at or after `at` that is neither white space nor inside a # comment.
std::size_t skip_pnm_space(const std::vector<std::uint8_t>& b, std::size_t at) {
  while (at < b.size() && (std::isspace(b[at]) || b[at] == '#')) {
    if (b[at] == '#')
      while (at < b.size() && b[at] != '\n') ++at;
    else
      ++at;
  }
  return at;
}

// "P5\n# comment\n640 480\n255\n": the two numbers after the magic, comments skipped.
ImageSize pnm_size(const std::string& path, const std::vector<std::uint8_t>& b) {
  std::size_t at = 2;
  std::uint64_t v[2] = {0, 0};
  for (std::uint64_t& x : v) {
    at = skip_pnm_space(b, at);
    int digits = 0;
    while (at < b.size() && std::isdigit(b[at]) && digits < 12) x = x * 10 + (b[at++] - '0'), ++digits;
    if (digits == 0 || digits == 12)
      bad_header(path, "PNM width x height", "the header holds no valid width and height");
  }
  return {v[0], v[1], 1};
}

}  // namespace

ImageFormat sniff_image_format(const std::string& path) {
  std::vector<std::uint8_t> b;
  std::uint64_t size = 0;
  if (!head_of(path, 4096, &b, &size) || b.empty()) return ImageFormat::unknown;
  auto starts = [&](const char* magic, std::size_t n) {
    return b.size() >= n && std::memcmp(b.data(), magic, n) == 0;
  };
  if (b.size() >= 132 && std::memcmp(&b[128], "DICM", 4) == 0) return ImageFormat::dicom;
  if (starts("\x89PNG\r\n\x1a\n", 8)) return ImageFormat::png;
  if (starts("II*\0", 4) || starts("MM\0*", 4) || starts("II+\0", 4) || starts("MM\0+", 4))
    return ImageFormat::tiff;
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' && std::isspace(b[2])) {
    // "P5 notes" is text: a PNM header goes on with its width (comments aside).
    const std::size_t at = skip_pnm_space(b, 3);
    if (at < b.size() && std::isdigit(b[at])) return ImageFormat::pnm;
  }
  if (starts("\xff\xd8\xff", 3)) return ImageFormat::jpeg;
  if (looks_like_raw_dicom(b, size)) return ImageFormat::dicom;
  return ImageFormat::unknown;
}

const char* image_format_name(ImageFormat f) {
  switch (f) {
    case ImageFormat::dicom: return "DICOM";
    case ImageFormat::png: return "PNG";
    case ImageFormat::tiff: return "TIFF";
    case ImageFormat::pnm: return "PNM";
    case ImageFormat::jpeg: return "JPEG";
    case ImageFormat::unknown: break;
  }
  return "unknown";
}

std::string unsupported_reason(ImageFormat f) {
  if (f == ImageFormat::jpeg)
    return "JPEG, not read: lossy compression blurs the wires, export DICOM, PNG or TIFF";
  if (f == ImageFormat::unknown) return "not an image: no DICOM, PNG, TIFF or PNM signature";
  return "";
}

void check_pixel_limits(const std::string& path, const std::string& field, const ImageSize& s) {
  if (s.width == 0 || s.height == 0)
    throw ImageError(path + ": " + field + ": " + std::to_string(s.width) + " x " +
                     std::to_string(s.height) + ": an image with no pixels");
  const std::string size = std::to_string(s.width) + " x " + std::to_string(s.height);
  const std::string limit = " is above the limit of " + mpx(kMaxImagePixels) + " (" +
                            std::to_string(kMaxImagePixels) +
                            " pixels) per image; bin or crop the image (docs/detection.md, "
                            "\"Image files\")";
  // Bound each side first, so that the products below cannot overflow 64 bits.
  if (s.width > kMaxImagePixels || s.height > kMaxImagePixels)
    throw ImageError(path + ": " + field + ": " + size + limit);
  const std::uint64_t per_frame = s.width * s.height;
  if (per_frame > kMaxImagePixels)
    throw ImageError(path + ": " + field + ": " + size + " = " + mpx(per_frame) + limit);
  if (s.frames > kMaxFilePixels || per_frame * s.frames > kMaxFilePixels)
    throw ImageError(path + ": " + field + ": " + std::to_string(s.frames) + " frames of " +
                     size + " = " + mpx(per_frame * std::min(s.frames, kMaxFilePixels)) +
                     " is above the limit of " + mpx(kMaxFilePixels) +
                     " per file; export fewer frames (docs/detection.md, \"Image files\")");
}

ImageSize read_raster_header(const std::string& path, ImageFormat f) {
  std::vector<std::uint8_t> b;
  std::uint64_t file_size = 0;
  if (!head_of(path, 4096, &b, &file_size)) throw ImageError(path + ": cannot open the file");
  ImageSize s;
  std::string field;
  switch (f) {
    case ImageFormat::png:
      s = png_size(path, b);
      field = "PNG IHDR width x height";
      break;
    case ImageFormat::tiff:
      if (b.size() < 8) bad_header(path, "TIFF header", "the file ends inside the header");
      s = tiff_size(path, b, file_size);
      field = "TIFF ImageWidth x ImageLength";
      break;
    case ImageFormat::pnm:
      s = pnm_size(path, b);
      field = "PNM width x height";
      break;
    default:
      throw ImageError(path + ": internal: read_raster_header given a " + image_format_name(f) +
                       " file");
  }
  check_pixel_limits(path, field, s);
  if (f == ImageFormat::png) check_png_stream(path, b);  // only once the size is bounded
  return s;
}

}  // namespace carm::fit
