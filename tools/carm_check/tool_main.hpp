// What carm-check's and carm-diff's mains share: output names derived from an input's
// name, and the mapping of failures to exit codes (docs/check.md).
#pragma once

#include "model_file.hpp"
#include "util/output_set.hpp"

#include <functional>
#include <iostream>
#include <string>

namespace carm::fit {

constexpr int kToolExitFailure = 1, kToolExitUsage = 2, kToolExitModel = 3;

// `path` without `ext` when it ends in it ("m.carm", ".carm" -> "m"), else `path`.
inline std::string path_stem(const std::string& path, const std::string& ext) {
  return path.size() > ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0
             ? path.substr(0, path.size() - ext.size())
             : path;
}

// Runs `run`. A model that cannot be loaded exits 3, a refused output path 2, anything else
// 1; each prints "TOOL: message" and what was written. `describe` turns the tool's own
// exceptions into their message ("" for an exception it does not know).
inline int run_tool(const char* tool, OutputSet& out, const std::function<int()>& run,
                    const std::function<std::string(const std::exception&)>& describe) {
  auto fail = [&](const std::string& message, int status) {
    std::cerr << tool << ": " << message << "\n" << out.written_line() << "\n";
    return status;
  };
  try {
    return run();
  } catch (const ModelLoadError& e) {
    return fail(e.what(), kToolExitModel);
  } catch (const OutputPathError& e) {
    return fail(e.what(), kToolExitUsage);
  } catch (const std::exception& e) {
    const std::string known = describe(e);
    return fail(known.empty() ? std::string("failed: ") + e.what() : known, kToolExitFailure);
  }
}

}  // namespace carm::fit
