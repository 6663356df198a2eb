#include "carm_export/trajectory.hpp"

#include "dataset/physical_ranges.hpp"
#include "util/decimals.hpp"  // significant
#include "util/option_range.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace carm::exporter {

namespace {

// Refuses a read-out no C-arm can have, naming where it came from.
void check_physical(const Readout& r) {
  using namespace carm::fit;
  for (const std::string& e :
       {range_error(r.where + ": alpha", r.alpha_deg, -kAlphaMaxAbsDeg, kAlphaMaxAbsDeg, "deg"),
        range_error(r.where + ": beta", r.beta_deg, -kBetaMaxAbsDeg, kBetaMaxAbsDeg, "deg"),
        range_error(r.where + ": sid", r.sid_mm, kSidMinMm, kSidMaxMm, "mm")})
    if (!e.empty()) throw TrajectoryError(e + " (the C-arm's physical range)");
}

// A finite decimal number filling all of `text`.
bool parse_number(const std::string& text, double* out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *out = std::strtod(text.c_str(), &end);
  return *end == '\0' && errno != ERANGE && std::isfinite(*out);
}


}  // namespace

std::vector<Readout> read_trajectory_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TrajectoryError(path + ": cannot open the trajectory file (check the path)");
  std::vector<Readout> out;
  std::string line;
  for (long line_no = 1; std::getline(in, line); ++line_no) {
    const std::string where = path + ":" + std::to_string(line_no);
    if (line.find('\0') != std::string::npos)
      throw TrajectoryError(where + ": holds a NUL byte; give text lines \"alpha beta sid\"");
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    for (char& c : line)
      if (c == ',' || c == '\t' || c == '\r') c = ' ';
    std::istringstream fields(line);
    std::vector<std::string> tok;
    for (std::string t; fields >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    Readout r;
    r.where = where;
    double* dst[3] = {&r.alpha_deg, &r.beta_deg, &r.sid_mm};
    if (tok.size() != 3)
      throw TrajectoryError(where + ": expected three numbers \"alpha beta sid\" (deg, deg, mm), "
                            "found " + std::to_string(tok.size()) + " fields");
    for (int i = 0; i < 3; ++i)
      if (!parse_number(tok[i], dst[i]))
        throw TrajectoryError(where + ": \"" + tok[i] + "\" is not a finite number; expected "
                              "\"alpha beta sid\" (deg, deg, mm)");
    check_physical(r);
    if (out.size() == kMaxReadouts)
      throw TrajectoryError(where + ": more than " + std::to_string(kMaxReadouts) +
                            " read-outs; split the trajectory");
    out.push_back(r);
  }
  if (in.bad()) throw TrajectoryError(path + ": read error");
  if (out.empty())
    throw TrajectoryError(path + ": no read-outs (every line is blank or a comment); give lines "
                          "\"alpha beta sid\"");
  return out;
}

namespace {

// One axis of the grid: "V" or "START:STOP:STEP".
std::vector<double> grid_axis(const std::string& name, const std::string& spec) {
  std::vector<std::string> parts;
  std::stringstream s(spec);
  for (std::string p; std::getline(s, p, ':');) parts.push_back(p);
  if (!spec.empty() && spec.back() == ':') parts.push_back("");
  std::vector<double> v(parts.size());
  for (std::size_t i = 0; i < parts.size(); ++i)
    if (!parse_number(parts[i], &v[i]))
      throw GridSyntaxError("--grid: " + name + "=" + spec + ": \"" + parts[i] +
                            "\" is not a finite number");
  if (v.size() == 1) return v;
  if (v.size() != 3)
    throw GridSyntaxError("--grid: " + name + "=" + spec +
                          ": give one value or START:STOP:STEP");
  const double start = v[0], stop = v[1], step = v[2];
  if (!(step > 0) || stop < start)
    throw GridSyntaxError("--grid: " + name + "=" + spec + ": needs STEP > 0 and STOP >= START");
  // The stop is included when it lies on the grid up to rounding (-60:60:0.1).
  const double n = std::floor((stop - start) / step + 1e-9) + 1;
  if (n > double(kMaxReadouts))
    throw GridSyntaxError("--grid: " + name + "=" + spec + ": more than " +
                          std::to_string(kMaxReadouts) + " values");
  std::vector<double> out;
  for (long i = 0; i < long(n); ++i) out.push_back(start + double(i) * step);
  return out;
}

}  // namespace

std::vector<Readout> grid_trajectory(const std::string& spec) {
  const char* names[3] = {"alpha", "beta", "sid"};
  std::vector<double> axis[3];
  bool seen[3] = {false, false, false};
  std::stringstream s(spec);
  for (std::string item; std::getline(s, item, ',');) {
    const auto eq = item.find('=');
    const std::string key = item.substr(0, eq);
    int k = -1;
    for (int i = 0; i < 3; ++i)
      if (key == names[i]) k = i;
    if (eq == std::string::npos || k < 0)
      throw GridSyntaxError("--grid: \"" + item + "\": expected alpha=..., beta=... or sid=...");
    if (seen[k]) throw GridSyntaxError("--grid: " + key + " is given twice");
    seen[k] = true;
    axis[k] = grid_axis(key, item.substr(eq + 1));
  }
  for (int i = 0; i < 3; ++i)
    if (!seen[i])
      throw GridSyntaxError(std::string("--grid: no ") + names[i] +
                            "= (give alpha=..., beta=... and sid=..., e.g. "
                            "alpha=-60:60:5,beta=-30:30:10,sid=1000)");
  if (double(axis[0].size()) * double(axis[1].size()) * double(axis[2].size()) >
      double(kMaxReadouts))
    throw GridSyntaxError("--grid: more than " + std::to_string(kMaxReadouts) + " read-outs");
  std::vector<Readout> out;
  for (double sid : axis[2])
    for (double beta : axis[1])
      for (double alpha : axis[0]) {
        Readout r;
        r.alpha_deg = alpha;
        r.beta_deg = beta;
        r.sid_mm = sid;
        r.where = "--grid point " + std::to_string(out.size() + 1) +
                  " (alpha=" + carm::fit::significant(alpha, 10) +
                  ", beta=" + carm::fit::significant(beta, 10) +
                  ", sid=" + carm::fit::significant(sid, 10) + ")";
        check_physical(r);
        out.push_back(r);
      }
  return out;
}

}  // namespace carm::exporter
