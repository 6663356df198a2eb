// The report's parameter table: values and 1-sigma of every parameter of the chain, in
// the order of ChainProblem's layout, with the reason of each held one.
#include "calib/fit_finish.hpp"

#include <algorithm>
#include <cmath>

namespace carm::fit {

std::vector<ParamReport> parameter_table(const ChainProblem& p, const solve::Covariance& cov,
                                         const std::vector<HeldParam>& held) {
  std::vector<ParamReport> out;
  const ChainState& s = p.state();
  const std::vector<std::string> names = p.names();
  auto held_at = [&](int idx) -> const HeldParam* {
    for (const HeldParam& h : held)
      if (h.index == idx) return &h;
    return nullptr;
  };
  auto sigma = [&](int i) { return cov.ok ? std::sqrt(std::max(0.0, cov.global(i, i))) : 0.0; };
  // One row; `idx` is the tangent index whose hold it reports (-1: never held).
  auto push = [&](const std::string& name, double value, double sig, int idx) {
    ParamReport r;
    r.name = name;
    r.value = value;
    r.sigma = sig;
    if (const HeldParam* h = idx >= 0 ? held_at(idx) : nullptr) {
      r.held = true;
      r.why = h->why;
      r.sigma = 0;
    }
    out.push_back(r);
  };
  // A block of scalars stored in the state in layout order.
  auto push_block = [&](const char* block, const double* values) {
    const auto [off, n] = p.block(block);
    for (int i = 0; i < n; ++i) push(names[off + i], values[i], sigma(off + i), off + i);
  };
  const char* ax = "xyz";
  auto push_rotation = [&](const char* block, const Mat3& R) {
    const int off = p.block(block).first;
    const Vec3 w = log_so3(R);
    for (int i = 0; i < 3; ++i)
      push(std::string(block) + ".rot." + ax[i], w(i), sigma(off + i), off + i);
  };

  push_rotation("E0", s.kin.E0_R);
  push_block("E0.t", s.kin.E0_t.data());
  push_block("r", &s.kin.r);
  // The axis a is a unit vector with a 2-D tangent: reported in 3-D, the covariance mapped
  // through the tangent basis; held when either tangent direction is.
  {
    const int off = p.block("a").first;
    const Eigen::Matrix<double, 3, 2> B = tangent_basis(s.kin.a);
    Mat3 ca = Mat3::Zero();
    if (cov.ok) ca = B * cov.global.block<2, 2>(off, off) * B.transpose();
    const int hold = held_at(off) ? off : (held_at(off + 1) ? off + 1 : -1);
    for (int i = 0; i < 3; ++i)
      push(std::string("a.") + ax[i], s.kin.a(i), std::sqrt(std::max(0.0, ca(i, i))), hold);
  }
  if (!p.config().tie_p_to_r) {
    const int off = p.block("p").first;
    push("p.x", s.kin.p.x(), sigma(off), off);
    push("p.z", s.kin.p.z(), sigma(off + 1), off + 1);
  }
  push_rotation("Eac", s.kin.Eac);
  push_block("f", &s.f);
  push_block("k", &s.k);
  push_block("delta", &s.delta);
  push_block("u0", s.cu.data());
  push_block("v0", s.cv.data());
  for (int c = 0; c < kFlexChannels; ++c)
    push_block((std::string("flex.") + flex_channel_name(c)).c_str(), s.flex[c].data());
  if (p.local_dim() == 2)
    for (std::size_t j = 0; j < s.pp.size(); ++j) {
      const double su = cov.ok ? std::sqrt(std::max(0.0, cov.local[j](0, 0))) : 0;
      const double sv = cov.ok ? std::sqrt(std::max(0.0, cov.local[j](1, 1))) : 0;
      push("pp[" + std::to_string(j) + "].u0", s.pp[j].x(), su, -1);
      push("pp[" + std::to_string(j) + "].v0", s.pp[j].y(), sv, -1);
    }
  return out;
}

}  // namespace carm::fit
