// UTF-8 as RFC 3629 has it: no overlong forms, no surrogates (U+D800..DFFF), nothing above
// U+10FFFF. One definition for the strict JSON reader, the dataset's strings and the blob.
#pragma once

#include <cstddef>
#include <string_view>

namespace carm::fit {

// The length of the UTF-8 sequence that starts `s`, 0 when it is not one (or `s` is empty).
std::size_t utf8_sequence_length(std::string_view s);

// true when all of `s` is valid UTF-8. NUL is valid UTF-8; callers that store C strings
// refuse it themselves.
bool valid_utf8(std::string_view s);

}  // namespace carm::fit
