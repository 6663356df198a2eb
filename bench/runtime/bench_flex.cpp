// carm_bench_flex: the median carm_eval time of the golden FLEX models (blob 1.1) against
// the golden M3 model, in the same run over the same sweep of read-outs, interleaved
// repetition by repetition, so that the ratio cancels the machine (bench/RESULTS.md).
//
//   carm_bench_flex [--reps N] [--golden-dir DIR] [--only m3_deg4|flex_poly|flex_gravity]
// --only times that model alone (for callgrind: count_instructions.sh --flex). DIR holds v1.0/m3_deg4.carm and v1.1/flex_poly.carm, v1.1/flex_gravity.carm. Exits 1
// when a blob does not load or a query fails (the sweep stays inside every model's domain).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "carm/carm.h"

namespace {

std::vector<unsigned char> read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(f), {});
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Bench {
  const char* name;
  carm_model model;
  std::vector<double> ns_per_eval;
};

}  // namespace

int main(int argc, char** argv) {
  int reps = 101;
  std::string dir = CARM_BENCH_GOLDEN_DIR;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) {
      reps = std::atoi(argv[++i]);
    } else if (a == "--golden-dir" && i + 1 < argc) {
      dir = argv[++i];
    } else if (a == "--only" && i + 1 < argc &&
               (std::string(argv[i + 1]) == "m3_deg4" || std::string(argv[i + 1]) == "flex_poly" ||
                std::string(argv[i + 1]) == "flex_gravity")) {
      only = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: carm_bench_flex [--reps N] [--golden-dir DIR] "
                   "[--only m3_deg4|flex_poly|flex_gravity]\n");
      return 2;
    }
  }
  if (reps < 1) {
    std::fprintf(stderr, "carm_bench_flex: --reps must be >= 1\n");
    return 2;
  }
  static Bench benches[] = {{"m3_deg4 (M3, degree 4)", {}, {}},
                            {"flex_poly (POLY order 2, LINEAR_SID)", {}, {}},
                            {"flex_gravity (GRAVITY order 2, FIXED)", {}, {}}};
  const char* files[] = {"/v1.0/m3_deg4.carm", "/v1.1/flex_poly.carm", "/v1.1/flex_gravity.carm"};
  for (int k = 0; k < 3; ++k) {
    const std::vector<unsigned char> blob = read_all(dir + files[k]);
    std::size_t bad = 0;
    const carm_status s = carm_load(&benches[k].model, blob.data(), blob.size(), &bad);
    if (s != CARM_OK) {
      std::fprintf(stderr, "carm_bench_flex: %s%s: %s at byte %zu (give --golden-dir)\n",
                   dir.c_str(), files[k], carm_status_name(s), bad);
      return 1;
    }
  }
  // Inside every domain: alpha -45 .. 55, beta -25 .. 25; SID 1100 (the FIXED model's) and
  // a fixed scatter for the rest; an LCG, the same sweep every run.
  const int n = 4096;
  std::vector<double> alpha(n), beta(n), sid(n);
  std::uint64_t st = 2026;
  auto uniform = [&st]() {
    st = st * 6364136223846793005ull + 1442695040888963407ull;
    return double(st >> 11) / double(1ull << 53);
  };
  for (int i = 0; i < n; ++i) {
    alpha[i] = -45 + 100 * uniform();
    beta[i] = -25 + 50 * uniform();
    sid[i] = 1100.0;
  }
  double sink = 0;
  for (int r = 0; r < reps; ++r)
    for (Bench& b : benches) {
      if (!only.empty() && std::string(b.name).compare(0, only.size() + 1, only + " ") != 0)
        continue;
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < n; ++i) {
        carm_pose p;
        if (carm_eval(&b.model, alpha[i], beta[i], sid[i], &p) != CARM_OK) {
          std::fprintf(stderr, "carm_bench_flex: %s fails at (%g, %g, %g)\n", b.name, alpha[i],
                       beta[i], sid[i]);
          return 1;
        }
        sink += p.P[0][3];
      }
      const auto t1 = std::chrono::steady_clock::now();
      b.ns_per_eval.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / n);
    }
  std::printf("carm_bench_flex: %d queries x %d interleaved repetitions (checksum %.6g)\n", n,
              reps, sink);
  if (!only.empty()) return 0;  // one model: no ratio
  const double m3 = median(benches[0].ns_per_eval);
  for (Bench& b : benches)
    std::printf("  %-40s median %7.1f ns per carm_eval   ratio to M3 %.2f\n", b.name,
                median(b.ns_per_eval), median(b.ns_per_eval) / m3);
  std::printf("ratio flex / M3 (largest): %.2f   (target <= 1.6)\n",
              std::max(median(benches[1].ns_per_eval), median(benches[2].ns_per_eval)) / m3);
  return 0;
}
