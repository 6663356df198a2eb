// The Model that the blob records, from a fitted chain: kind, kinematics, focal law,
// principal point, the calibrated domain and the provenance.
#include "calib/fit_finish.hpp"

#include <algorithm>
#include <ctime>

namespace carm::fit {

Model build_model(ModelKind kind, const ChainProblem& p, const Dataset& data, double sid_main,
                  const std::vector<PerViewCamera>& cams, const Tolerances& tol,
                  std::vector<std::string>* notes) {
  const ChainData& d = p.data();
  const ChainState& s = p.state();
  Model m;
  m.kind = kind;
  m.flags = data.dewarped ? kModelDewarped : 0u;  // the points were dewarped before the fit
  // the fit ran on points flipped into the proper frame (calibrate): the blob says how to
  // flip the model's camera back to the image as read out
  m.flags |= readout_flags(data.flipped_from);
  if (data.width > 0) m.image_width = static_cast<std::uint32_t>(data.width);
  if (data.height > 0) m.image_height = static_cast<std::uint32_t>(data.height);
  m.kin = s.kin;
  const ViewRange vr = view_range(d);
  m.domain.alpha_min_deg = vr.alpha_min;
  m.domain.alpha_max_deg = vr.alpha_max;
  m.domain.beta_min_deg = vr.beta_min;
  m.domain.beta_max_deg = vr.beta_max;
  m.domain.sid_min_mm = vr.sid_min;
  m.domain.sid_max_mm = vr.sid_max;
  m.domain.angle_tol_deg = tol.view_match_deg;
  m.domain.sid_tol_mm = tol.view_match_mm;
  for (const ChainView& v : d.views) m.domain.views.push_back({v.alpha_deg, v.beta_deg, v.sid_mm});
  const AnglePoly frame = poly_frame(m.domain.views, 0);
  m.u0_poly = frame;
  m.v0_poly = frame;
  if (p.config().focal == FocalKind::Fixed) {
    m.focal_kind = FocalKind::Fixed;
    m.f_px = s.f;
    m.sid_cal_mm = sid_main;
    m.pixel_pitch_mm = data.pixel_spacing_mm > 0 ? data.pixel_spacing_mm : sid_main / s.f;
    if (!(data.pixel_spacing_mm > 0))
      notes->push_back("the dataset gives no pixel spacing: pixel_pitch_mm set to sid / f = " +
                       decimals(m.pixel_pitch_mm, 5) + " mm");
  } else {
    m.focal_kind = FocalKind::LinearSid;
    m.k_px_per_mm = s.k;
    m.delta_mm = s.delta;
    m.pixel_pitch_mm = 1.0 / s.k;
    // Plate views count in the SID domain of M3: their SIDs fixed the focal law.
    for (const DatasetView& v : data.views)
      if (v.setup == Setup::PlateOnDetector) {
        m.domain.sid_min_mm = std::min(m.domain.sid_min_mm, v.sid_mm);
        m.domain.sid_max_mm = std::max(m.domain.sid_max_mm, v.sid_mm);
      }
  }
  if (!p.config().pp_per_view) {
    m.u0_poly.degree = p.config().deg_u;
    m.u0_poly.coef = s.cu;
    m.v0_poly.degree = p.config().deg_v;
    m.v0_poly.coef = s.cv;
  } else {
    // M1 and per-view: the mean principal point as a degree-0 polynomial.
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& pp : s.pp) mean += pp;
    mean /= std::max<std::size_t>(1, s.pp.size());
    m.u0_poly.coef = {mean.x()};
    m.v0_poly.coef = {mean.y()};
  }
  if (kind == ModelKind::Flex) {
    m.flex.basis = p.config().flex_basis;
    m.flex.coef = s.flex;
  }
  if (kind == ModelKind::M1) m.view_pp = s.pp;
  if (kind == ModelKind::PerView) {
    m.view_cams = cams;
    m.focal_kind = FocalKind::Fixed;
  }
  m.meta.created_unix_s = static_cast<std::int64_t>(std::time(nullptr));
  m.meta.device = data.device.substr(0, 255);  // META's string limit (docs/blob-format.md)
  m.meta.phantom = data.phantom_name.substr(0, 255);
  m.meta.fitter_version = "carm-fit " CARM_FITTER_VERSION;
  return m;
}

}  // namespace carm::fit
