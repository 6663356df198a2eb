/* carm_status_name and the loaded-marker check. */
#include "carm_internal.h"

const char *carm_status_name(carm_status status) {
  switch (status) {
    case CARM_OK: return "ok";
    case CARM_ERR_NULL_ARGUMENT: return "null_argument";
    case CARM_ERR_TRUNCATED: return "truncated";
    case CARM_ERR_BAD_MAGIC: return "bad_magic";
    case CARM_ERR_UNSUPPORTED_VERSION: return "unsupported_version";
    case CARM_ERR_FILE_SIZE: return "file_size";
    case CARM_ERR_CRC: return "crc";
    case CARM_ERR_FRAMING: return "framing";
    case CARM_ERR_UNKNOWN_CRITICAL: return "unknown_critical";
    case CARM_ERR_CRITICAL_FLAG: return "critical_flag";
    case CARM_ERR_MISSING_SECTION: return "missing_section";
    case CARM_ERR_FORBIDDEN_SECTION: return "forbidden_section";
    case CARM_ERR_DUPLICATE_SECTION: return "duplicate_section";
    case CARM_ERR_SECTION_SIZE: return "section_size";
    case CARM_ERR_RESERVED: return "reserved";
    case CARM_ERR_BAD_VALUE: return "bad_value";
    case CARM_ERR_NOT_ROTATION: return "not_rotation";
    case CARM_ERR_LIMIT: return "limit";
    case CARM_ERR_NOT_LOADED: return "not_loaded";
    case CARM_ERR_NONFINITE_INPUT: return "nonfinite_input";
    case CARM_ERR_SID_NOT_CALIBRATED: return "sid_not_calibrated";
    case CARM_ERR_BEHIND_SOURCE: return "behind_source";
    case CARM_ERR_BAD_POSE: return "bad_pose";
    case CARM_ERR_NONFINITE_RESULT: return "nonfinite_result";
    case CARM__STATUS_FORCE_32BIT: break; /* not a status */
  }
  return "unknown";
}
