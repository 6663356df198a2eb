// The axis check (32)-(33) of the paper: from each view's own camera, undo the rest of the
// chain; what remains must be a rotation by the recorded angle about the fitted axis.
#include "calib/fit_finish.hpp"

#include <algorithm>
#include <cmath>

namespace carm::fit {

namespace {

// Angle (deg) and axis of the rotation part of T, the axis turned to the side of `sense`.
void angle_axis(const Mat4& T, const Vec3& sense, double* angle_deg, Vec3* axis) {
  const Eigen::AngleAxisd aa(Mat3(T.topLeftCorner<3, 3>()));
  *axis = aa.axis();
  *angle_deg = aa.angle() / kDegToRad;
  if (axis->dot(sense) < 0) {
    *axis = -*axis;
    *angle_deg = -*angle_deg;
  }
}

}  // namespace

std::vector<AxisCheckRow> axis_check(const ChainData& d, const Kinematics& kin,
                                     const std::vector<PerViewCamera>& cams, const Tolerances& tol) {
  std::vector<AxisCheckRow> rows;
  const Mat4 E0 = rigid(kin.E0_R, kin.E0_t), Eac = rigid(kin.Eac, Vec3::Zero());
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const ChainView& v = d.views[j];
    const Mat4 Ti = rigid(cams[j].R.transpose(), -cams[j].R.transpose() * cams[j].t);
    const Mat4 Ea = E0.inverse() * Ti * Eac.inverse() * ebeta(kin.r, v.beta_deg).inverse();
    const Mat4 Eb = ealpha(kin, v.alpha_deg).inverse() * E0.inverse() * Ti * Eac.inverse();
    AxisCheckRow row;
    row.dataset_index = v.dataset_index;
    row.alpha_deg = v.alpha_deg;
    row.beta_deg = v.beta_deg;
    double anga = 0, angb = 0;
    Vec3 axa, axb;
    angle_axis(Ea, kin.a, &anga, &axa);
    angle_axis(Eb, Vec3::UnitX(), &angb, &axb);
    row.alpha_angle_err_deg = std::fabs(anga - v.alpha_deg);
    if (std::fabs(v.alpha_deg) > tol.same_angle_deg)
      row.alpha_axis_err_deg = std::acos(std::min(1.0, axa.dot(kin.a))) / kDegToRad;
    row.beta_angle_err_deg = std::fabs(angb - v.beta_deg);
    if (std::fabs(v.beta_deg) > tol.same_angle_deg)
      row.beta_axis_err_deg = std::acos(std::min(1.0, axb.x())) / kDegToRad;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace carm::fit
