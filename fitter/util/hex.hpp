// Lower-case hex text of bytes, and back.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace carm::fit {

std::string to_hex(const std::uint8_t* data, std::size_t size);
// Throws std::invalid_argument when `text` is not an even number of hex digits.
std::vector<std::uint8_t> from_hex(const std::string& text);

}  // namespace carm::fit
