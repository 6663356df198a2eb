/* carm_get_info: what a loaded model says about itself. */
#include "carm_internal.h"

#include <string.h>

carm_status carm_get_info(const carm_model *m, carm_info *info) {
  if (!m || !info) return CARM_ERR_NULL_ARGUMENT;
  if (!carm__is_loaded(m)) return CARM_ERR_NOT_LOADED;
  memset(info, 0, sizeof *info);
  info->kind = (carm_model_kind)m->kind;
  info->version_minor = m->version_minor;
  info->dewarped = m->flags & 1u;
  info->readout = (m->flags & CARM__FLAG_MIRRORED_U)   ? CARM_READOUT_MIRRORED_U
                  : (m->flags & CARM__FLAG_MIRRORED_V) ? CARM_READOUT_MIRRORED_V
                                                       : CARM_READOUT_PROPER;
  info->image_width = m->image_width;
  info->image_height = m->image_height;
  info->pixel_pitch_mm = m->pixel_pitch_mm;
  info->alpha_min_deg = m->alpha_min;
  info->alpha_max_deg = m->alpha_max;
  info->beta_min_deg = m->beta_min;
  info->beta_max_deg = m->beta_max;
  info->sid_min_mm = m->sid_min;
  info->sid_max_mm = m->sid_max;
  info->n_views = m->n_views;
  info->has_meta = m->has_meta;
  info->created_unix_s = m->created_unix_s;
  memcpy(info->dataset_sha256, m->dataset_sha256, sizeof info->dataset_sha256);
  info->rms_px = m->rms_px;
  info->mean_px = m->mean_px;
  info->max_px = m->max_px;
  info->n_points = m->n_points;
  info->n_rejected = m->n_rejected;
  info->seed = m->seed;
  memcpy(info->device, m->device, sizeof info->device);
  memcpy(info->phantom, m->phantom, sizeof info->phantom);
  memcpy(info->fitter_version, m->fitter_version, sizeof info->fitter_version);
  info->truncated = m->meta_truncated;
  return CARM_OK;
}
