#include "carm_export/export_formats.hpp"

#include "carm_export/rtk_geometry.hpp"

#include <cmath>
#include <string>

#include "util/decimals.hpp"  // exact_text

namespace carm::exporter {

namespace {

// %.17g: every double comes back bit for bit. Poses from carm_eval are finite.
std::string num(double v) {
  return carm::fit::exact_text(v);
}

std::string flags_text(std::uint32_t flags, const char* sep, const char* quote) {
  std::string s;
  auto add = [&](const char* name) {
    if (!s.empty()) s += sep;
    s += std::string(quote) + name + quote;
  };
  if (flags & CARM_FLAG_OUTSIDE_DOMAIN) add("outside_domain");
  if (flags & CARM_FLAG_NOT_CALIBRATED_VIEW) add("not_calibrated_view");
  return s;
}

std::string xml_escaped(const std::string& s) {
  std::string o;
  for (const char c : s) {
    if (c == '&') o += "&amp;";
    else if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '-') o += "&#45;";  // "--" may not appear inside an XML comment
    else if (static_cast<unsigned char>(c) >= 0x20) o += c;
  }
  return o;
}

std::string json_escaped(const std::string& s) {
  std::string o;
  for (const char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    o += c;
  }
  return o;
}

// What the projtable comment says about a model of a mirrored read-out.
std::string readout_words(unsigned readout) {
  if (readout == CARM_READOUT_MIRRORED_U)
    return " (the model's detector reads out mirrored in u: these are its images as read out)";
  if (readout == CARM_READOUT_MIRRORED_V)
    return " (the model's detector reads out mirrored in v: these matrices are of its images "
           "turned a half turn)";
  return "";
}

}  // namespace

std::string export_csv(const std::vector<ExportView>& views) {
  std::string o = "alpha_deg,beta_deg,sid_mm";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) o += ",P" + std::to_string(r) + std::to_string(c);
  o += ",flags\n";
  for (const ExportView& v : views) {
    o += num(v.readout.alpha_deg) + "," + num(v.readout.beta_deg) + "," + num(v.readout.sid_mm);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) o += "," + num(v.pose.P[r][c]);
    o += "," + flags_text(v.pose.flags, "|", "") + "\n";
  }
  return o;
}

std::string export_json(const std::vector<ExportView>& views, const ModelSummary& model) {
  std::string o = "{\"format\": \"carm-export\", \"version\": 1,\n";
  o += " \"model\": \"" + json_escaped(model.path) + "\", \"model_kind\": \"" + model.kind + "\",\n";
  o += " \"image\": {\"width\": " + std::to_string(model.width) +
       ", \"height\": " + std::to_string(model.height) +
       ", \"pixel_pitch_mm\": " + num(model.pixel_pitch_mm) +
       (model.readout == CARM_READOUT_MIRRORED_U   ? ", \"readout\": \"mirrored-u\""
        : model.readout == CARM_READOUT_MIRRORED_V ? ", \"readout\": \"mirrored-v\""
                                                   : "") +
       "},\n";
  o += " \"P\": \"world mm -> homogeneous px, centre of the top-left pixel at (0, 0), as "
       "carm-query\",\n \"views\": [";
  for (std::size_t i = 0; i < views.size(); ++i) {
    const ExportView& v = views[i];
    o += i ? ",\n  " : "\n  ";
    o += "{\"alpha_deg\": " + num(v.readout.alpha_deg) + ", \"beta_deg\": " +
         num(v.readout.beta_deg) + ", \"sid_mm\": " + num(v.readout.sid_mm) + ", \"P\": [";
    for (int r = 0; r < 3; ++r) {
      o += r ? ", [" : "[";
      for (int c = 0; c < 4; ++c) o += (c ? ", " : "") + num(v.pose.P[r][c]);
      o += "]";
    }
    o += "], \"flags\": [" + flags_text(v.pose.flags, ", ", "\"") + "]}";
  }
  o += "\n ]}\n";
  return o;
}

carm_pose proper_pose(const carm_pose& pose, unsigned readout, int width, int height) {
  carm_pose p = pose;
  const int row = readout == CARM_READOUT_MIRRORED_U ? 0 : readout == CARM_READOUT_MIRRORED_V ? 1 : -1;
  if (row < 0) return p;
  const double n = (row == 0 ? width : height) - 1.0;
  for (int c = 0; c < 3; ++c) p.K[row][c] = n * pose.K[2][c] - pose.K[row][c];
  for (int c = 0; c < 4; ++c) p.P[row][c] = n * pose.P[2][c] - pose.P[row][c];
  return p;
}

void projtable_matrix(const carm_pose& pose, const ModelSummary& model, double out[3][4]) {
  const carm_pose proper = proper_pose(pose, model.readout, model.width, model.height);
  // F * P with F = [[-1, 0, W - 1], [0, 1, 0], [0, 0, 1]] (tools/import_projtable flip_u).
  for (int c = 0; c < 4; ++c) {
    out[0][c] = -proper.P[0][c] + (model.width - 1.0) * proper.P[2][c];
    out[1][c] = proper.P[1][c];
    out[2][c] = proper.P[2][c];
  }
  const double depth_norm =
      std::sqrt(out[2][0] * out[2][0] + out[2][1] * out[2][1] + out[2][2] * out[2][2]);
  // carm's P has w = depth > 0 in front; P(2, 3) > 0 keeps that sign under the scaling.
  const double s = out[2][3] > 1e-6 * depth_norm ? out[2][3] : depth_norm;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) out[r][c] /= s;
}

std::string export_projtable(const std::vector<ExportView>& views, const ModelSummary& model,
                             const std::string& date) {
  std::string o = "projtable version 3\n" + date + "\n\n";
  o += "# format: angle / entries of projection matrices\n";
  o += "# carm-export of " + model.path + " (" + model.kind + "), image " +
       std::to_string(model.width) + " x " + std::to_string(model.height) + " px at " +
       num(model.pixel_pitch_mm) + " mm; mirrored in u (u' = W - 1 - u) as CONRAD's Artis table" +
       readout_words(model.readout) + "\n";
  o += std::to_string(views.size()) + "\n";
  for (std::size_t i = 0; i < views.size(); ++i) {
    const ExportView& v = views[i];
    double P[3][4];
    projtable_matrix(v.pose, model, P);
    o += "\n@ " + std::to_string(i + 1) + "\n";
    o += num(v.readout.alpha_deg) + " " + num(v.readout.beta_deg) + "\n";
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) o += num(P[r][c]) + " ";
      o += "\n";
    }
  }
  return o;
}

std::string export_rtk(const std::vector<ExportView>& views, const ModelSummary& model,
                       double square_pixels_px) {
  const double p = model.pixel_pitch_mm;
  int n_approx = 0;
  double worst_move = 0;
  std::string worst_where;
  const double ox = -0.5 * (model.width - 1) * p, oy = -0.5 * (model.height - 1) * p;
  std::string head = "<?xml version=\"1.0\"?>\n<!DOCTYPE RTKGEOMETRY>\n";
  head += "<!-- carm-export of " + xml_escaped(model.path) + " (" + model.kind + "), " +
          std::to_string(views.size()) +
          " views. World = the model's world frame (mm).\n"
          "     Projection images: " +
          std::to_string(model.width) + " x " + std::to_string(model.height) + " px, spacing " +
          num(p) +
          " mm, flipped top to bottom\n"
          "     (carm's row v becomes row H - 1 - v), origin (" +
          num(ox) + ", " + num(oy) +
          ") mm;\n     or not flipped, with direction diag(1, -1) and origin (" + num(ox) + ", " +
          num(-oy) + ") mm. docs/export.md -->\n";
  std::string o;  // the projections
  if (model.readout != CARM_READOUT_PROPER)
    head += std::string("<!-- The model's detector reads out mirrored in ") +
            (model.readout == CARM_READOUT_MIRRORED_U ? "u" : "v") +
            ", which RTK's geometry cannot express: this is the proper camera, of the images "
            "flipped " +
            (model.readout == CARM_READOUT_MIRRORED_U ? "left to right (u' = W - 1 - u)"
                                                      : "top to bottom (v' = H - 1 - v)") +
            " before the flip above. docs/export.md -->\n";
  for (const ExportView& v : views) {
    const carm_pose proper = proper_pose(v.pose, model.readout, model.width, model.height);
    double K[3][3], R[3][3], S[3];
    for (int i = 0; i < 3; ++i) {
      S[i] = proper.source_w[i];
      for (int j = 0; j < 3; ++j) {
        K[i][j] = proper.K[i][j];
        R[i][j] = proper.R[i][j];
      }
    }
    std::string approx;
    if (square_pixels_px > 0 && !has_square_pixels(K)) {
      const SquarePixelCamera c = nearest_square_pixel_camera(K, model.width, model.height);
      if (!(c.max_move_px <= square_pixels_px))
        throw RtkRepresentationError(v.readout.where +
                                     ": the nearest square-pixel camera moves this view's image "
                                     "points by up to " +
                                     num(c.max_move_px) + " px, above --square-pixels " +
                                     num(square_pixels_px) + " (K has skew " + num(K[0][1]) +
                                     " px, fy/fx " + num(K[1][1] / K[0][0]) +
                                     "; --format csv, json or projtable keep the full 3x4 "
                                     "matrix)");
      std::copy(&c.K[0][0], &c.K[0][0] + 9, &K[0][0]);
      approx = ", nearest square-pixel camera: image points moved by up to " + num(c.max_move_px) +
               " px, rms " + num(c.rms_move_px) + " px";
      ++n_approx;
      if (c.max_move_px > worst_move) {
        worst_move = c.max_move_px;
        worst_where = v.readout.where;
      }
    }
    const RtkProjection g = rtk_projection(K, R, S, model.width, model.height, p, v.readout.where);
    o += "  <Projection>\n";
    o += "    <!-- alpha " + num(v.readout.alpha_deg) + " deg, beta " + num(v.readout.beta_deg) +
         " deg, sid " + num(v.readout.sid_mm) + " mm" +
         (v.pose.flags ? " (" + flags_text(v.pose.flags, ", ", "") + ")" : std::string()) + approx +
         " -->\n";
    auto put = [&](const char* tag, double x) {
      o += std::string("    <") + tag + ">" + num(x) + "</" + tag + ">\n";
    };
    put("SourceToIsocenterDistance", g.sid_mm);
    put("SourceToDetectorDistance", g.sdd_mm);
    put("GantryAngle", g.gantry_deg);
    put("OutOfPlaneAngle", g.out_of_plane_deg);
    put("InPlaneAngle", g.in_plane_deg);
    put("SourceOffsetX", g.source_offset_x_mm);
    put("SourceOffsetY", g.source_offset_y_mm);
    put("ProjectionOffsetX", g.projection_offset_x_mm);
    put("ProjectionOffsetY", g.projection_offset_y_mm);
    o += "    <Matrix>\n";
    for (int r = 0; r < 3; ++r) {
      o += "      ";
      for (int c = 0; c < 4; ++c) o += (c ? " " : "") + num(g.matrix[r][c]);
      o += "\n";
    }
    o += "    </Matrix>\n  </Projection>\n";
  }
  if (n_approx > 0)
    head += "<!-- Approximated (square-pixels option, " + num(square_pixels_px) +
            " px): " + std::to_string(n_approx) + " of " + std::to_string(views.size()) +
            " views have skew or non-square pixels, which RTK cannot hold; each is the nearest "
            "square-pixel camera with the same pose, moving image points by up to " +
            num(worst_move) + " px (" + xml_escaped(worst_where) + "). docs/export.md -->\n";
  return head + "<RTKThreeDCircularGeometry version=\"3\">\n" + o +
         "</RTKThreeDCircularGeometry>\n";
}

}  // namespace carm::exporter
