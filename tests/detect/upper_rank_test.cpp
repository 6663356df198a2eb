// upper_rank (crossings.hpp) against std::nth_element on a copy: the same element for every
// rank, size and distribution, including inputs whose every-32nd subsample misleads the
// threshold (the fallback path) and inputs of ties.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "detect/crossings.hpp"

using carm::fit::detail::upper_rank;

namespace {

float by_nth_element(std::vector<float> v, size_t k) {
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

void expect_same(const std::vector<float>& v, size_t k) {
  std::vector<float> w = v;
  EXPECT_EQ(upper_rank(&w, k), by_nth_element(v, k)) << "n " << v.size() << ", k " << k;
}

}  // namespace

TEST(UpperRank, MatchesNthElementOnRandomArrays) {
  std::mt19937 rng(7);
  std::normal_distribution<float> normal(0.f, 1.f);
  std::exponential_distribution<float> expo(1.f);
  for (size_t n : {1u, 2u, 31u, 32u, 33u, 100u, 1000u, 65536u, 70001u}) {
    for (int dist = 0; dist < 3; ++dist) {
      std::vector<float> v(n);
      for (float& x : v) x = dist == 0 ? normal(rng) : dist == 1 ? expo(rng) : float(rng() % 50);
      for (size_t k : {n * 95 / 100, n * 99 / 100, n * 995 / 1000, n - 1, n / 2, size_t(0)})
        expect_same(v, std::min(k, n - 1));
    }
  }
}

TEST(UpperRank, MisleadingSubsampleFallsBackToTheSameElement) {
  // Every 32nd value (the subsample) is the largest of the array: the threshold it gives
  // leaves fewer values above it than the rank needs.
  std::vector<float> v(65536);
  for (size_t i = 0; i < v.size(); ++i) v[i] = i % 32 == 0 ? 1000.f + float(i) : float(i % 997);
  for (size_t k : {v.size() * 95 / 100, v.size() * 99 / 100, v.size() - 1}) expect_same(v, k);
  // And the opposite: the subsample is the smallest.
  for (size_t i = 0; i < v.size(); ++i) v[i] = i % 32 == 0 ? -1.f : float(i % 997);
  for (size_t k : {v.size() * 95 / 100, v.size() * 99 / 100, size_t(0)}) expect_same(v, k);
}

TEST(UpperRank, TiesAndConstantArrays) {
  std::vector<float> same(5000, 3.5f);
  expect_same(same, 4950);
  std::vector<float> two(5000, 1.f);
  for (size_t i = 0; i < 60; ++i) two[i * 83] = 2.f;  // 60 larger values: rank 4949 is 1.f
  expect_same(two, 4949);
  expect_same(two, 4940);
  expect_same(two, 4999);
}
