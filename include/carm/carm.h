/* carm runtime: load a calibrated C-arm model (.carm blob, docs/blob-format.md) and
 * evaluate the projection geometry at any console read-out (alpha, beta, SID).
 *
 * ISO C99; usable from C++. No heap, no stdio, no global or static mutable state.
 *
 * Conventions (MODEL.md, docs/conventions.md):
 *   - angles in degrees, lengths in mm, pixels with the centre of the top-left pixel at (0, 0);
 *   - alpha = primary angle (LAO +), beta = secondary angle (CRA +), sid = console SID;
 *   - R, t map world (phantom) coordinates to the camera frame: X_cam = R X_w + t;
 *   - P = K [R | t] (3x4, unscaled); a world point X projects to (P X~)[0..1] / (P X~)[2].
 *
 * Thread-safety: carm_load writes only the model it is given. Every other function takes
 * const inputs, writes only its outputs, and is pure and reentrant: any number of threads
 * may evaluate one loaded model at the same time without locking.
 *
 * Statuses: every fallible call returns a carm_status. The numbers are stable: they are
 * never renumbered; new ones are only appended.
 *
 * Precision: carm_real is double, or float when CARM_SINGLE_PRECISION is defined (the CMake
 * target carm::runtime_f32 defines it PUBLIC). Blob values are read and validated as double
 * in both builds, then stored as carm_real. The float library's symbols end in _f32 (see
 * below), so a program may link both. See docs/runtime.md for the single-precision pixel
 * error.
 */
#ifndef CARM_CARM_H
#define CARM_CARM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- version ------------------------------------------------------------------------- */

/* The carm release this header belongs to (CMakeLists.txt project VERSION; a test checks
 * that they agree). CARM_VERSION_NUMBER = major * 1000000 + minor * 1000 + patch, the value
 * carm_version() returns for the library actually linked. */
#define CARM_VERSION_MAJOR 0
#define CARM_VERSION_MINOR 1
#define CARM_VERSION_PATCH 0
#define CARM_VERSION_STRING "0.1.0"
#define CARM_VERSION_NUMBER \
  (CARM_VERSION_MAJOR * 1000000UL + CARM_VERSION_MINOR * 1000UL + CARM_VERSION_PATCH)

/* ---- configuration -------------------------------------------------------------------- */

#ifdef CARM_SINGLE_PRECISION
typedef float carm_real;
#else
typedef double carm_real;
#endif

/* The float build has its own names (CMSIS-DSP style): every public function and struct of
 * carm_runtime_f32 ends in _f32, while user code keeps writing carm_load, carm_model, ...
 * So one program may link both libraries, each translation unit using the precision it was
 * compiled for, and a unit compiled for one precision cannot link against the other's
 * library by mistake (an undefined symbol instead of a corrupted model). */
#ifdef CARM_SINGLE_PRECISION
#define carm_status_name carm_status_name_f32
#define carm_load carm_load_f32
#define carm_eval carm_eval_f32
#define carm_project carm_project_f32
#define carm_backproject carm_backproject_f32
#define carm_get_info carm_get_info_f32
#define carm_crc32 carm_crc32_f32
#define carm_version carm_version_f32
#define carm_version_string carm_version_string_f32
#define carm_model carm_model_f32
#define carm_pose carm_pose_f32
#define carm_info carm_info_f32
#endif

/* Limits of the fixed-size carm_model. Each may be overridden (-D...) when building both the
 * runtime and its users (a mismatch between the two corrupts memory); a blob above a limit
 * is rejected with CARM_ERR_LIMIT, never truncated. The defaults hold the paper's and the
 * demo's protocols (56 and 112 views) for M1 and PER_VIEW; the fitter's blob writer refuses
 * any model above them (fitter/blob/blob.hpp kBlobMax*). With the defaults,
 * sizeof(carm_model) is 19616 bytes in double and 9928 in float precision (x86-64 and
 * Cortex-M4F alike; docs/runtime.md): on a small MCU keep it static, or lower the limits. */
#ifndef CARM_MAX_VIEWS            /* calibrated views listed in DOMN (validated, any kind) */
#define CARM_MAX_VIEWS 1024       /* = the format's own maximum */
#endif
#ifndef CARM_MAX_M1_VIEWS         /* M1: views stored (alpha, beta, u0, v0 each) */
#define CARM_MAX_M1_VIEWS 128
#endif
#ifndef CARM_MAX_PER_VIEW_VIEWS   /* PER_VIEW: views stored (key + f, u0, v0, R, t each) */
#define CARM_MAX_PER_VIEW_VIEWS 128
#endif
#ifndef CARM_META_STRING_CAPACITY /* bytes kept of each META string, NUL included */
#define CARM_META_STRING_CAPACITY 32
#endif
#define CARM_MAX_POLY_DEGREE 6    /* fixed by the format */
#define CARM_MAX_POLY_TERMS 28    /* (6 + 1)(6 + 2) / 2 */
#define CARM_FLEX_CHANNELS 9      /* rot.x .. rot.z, t.x .. t.z, focal, aspect, skew */
#define CARM_MAX_FLEX_TERMS 28    /* POLY of order 6 (GRAVITY has at most 9) */
#define CARM__FLEX_LANES 12       /* private: the 9 channels, u0, v0, a zero pad */

/* Attributes; they vanish on compilers that lack them. Define CARM_NO_ATTRIBUTES to drop
 * them all (tests that pass NULL on purpose do so). */
#if !defined(CARM_NO_ATTRIBUTES) && (defined(__GNUC__) || defined(__clang__))
#define CARM_WARN_UNUSED __attribute__((warn_unused_result))
/* The library itself is compiled without nonnull so that its own NULL checks stay. */
#if defined(CARM__BUILDING_RUNTIME)
#define CARM_NONNULL(...)
#else
#define CARM_NONNULL(...) __attribute__((nonnull(__VA_ARGS__)))
#endif
#else
#define CARM_WARN_UNUSED
#define CARM_NONNULL(...)
#endif

/* ---- statuses ------------------------------------------------------------------------- */

typedef enum carm_status {
  CARM_OK = 0,
  CARM_ERR_NULL_ARGUMENT = 1,      /* a required pointer argument is NULL */
  /* carm_load: the blob (bad_offset names the first field found bad) */
  CARM_ERR_TRUNCATED = 2,          /* fewer bytes than the header or a section needs */
  CARM_ERR_BAD_MAGIC = 3,          /* the 8 magic bytes do not match */
  CARM_ERR_UNSUPPORTED_VERSION = 4,/* version_major is not 1 (a newer major) */
  CARM_ERR_FILE_SIZE = 5,          /* header file_size differs from the bytes given */
  CARM_ERR_CRC = 6,                /* the CRC-32 does not match */
  CARM_ERR_FRAMING = 7,            /* section_count / section sizes do not fill the file */
  CARM_ERR_UNKNOWN_CRITICAL = 8,   /* a section this reader does not know has its critical bit */
  CARM_ERR_CRITICAL_FLAG = 9,      /* a known section carries the wrong critical bit */
  CARM_ERR_MISSING_SECTION = 10,   /* a section the model kind requires is absent (or MODL not first) */
  CARM_ERR_FORBIDDEN_SECTION = 11, /* a section the model kind forbids is present */
  CARM_ERR_DUPLICATE_SECTION = 12, /* a tag appears twice */
  CARM_ERR_SECTION_SIZE = 13,      /* payload_size differs from what its counts imply */
  CARM_ERR_RESERVED = 14,          /* a reserved field or bit is not zero */
  CARM_ERR_BAD_VALUE = 15,         /* a value is non-finite or outside its allowed range */
  CARM_ERR_NOT_ROTATION = 16,      /* a rotation fails max|R^T R - I| <= 1e-9, det > 0; or |a| != 1 */
  CARM_ERR_LIMIT = 17,             /* a count exceeds this reader's limits (CARM_MAX_*) */
  /* carm_eval / carm_project / carm_backproject */
  CARM_ERR_NOT_LOADED = 18,        /* the model was never loaded, or its last load failed */
  CARM_ERR_NONFINITE_INPUT = 19,   /* a query value is NaN or +-Inf */
  CARM_ERR_SID_NOT_CALIBRATED = 20,/* the model cannot answer at this SID */
  CARM_ERR_BEHIND_SOURCE = 21,     /* carm_project: the point is at or behind the source plane */
  CARM_ERR_BAD_POSE = 22,          /* a pose with f <= 0, or a non-finite K, R, t or source */
  CARM_ERR_NONFINITE_RESULT = 23,  /* carm_eval, carm_project, carm_backproject: the result
                                      would be NaN or infinite (overflow: absurd magnitudes in
                                      the blob, e.g. 1e300 mm, or in the query / point) */
  /* Not a status, never returned: makes the enum 32 bits on every ABI (arm-none-eabi's short
   * enums would make it 1 byte), so that structs and calls match across compilers. */
  CARM__STATUS_FORCE_32BIT = 0x7FFFFFFF
} carm_status;

/* A short, lower-case, constant name for a status ("ok", "crc", "sid_not_calibrated", ...);
 * "unknown" for a number not listed above. Never NULL. */
const char *carm_status_name(carm_status status);

/* ---- flags of an evaluation (same bits as fitter EvalFlags) ---------------------------- */

#define CARM_FLAG_OUTSIDE_DOMAIN 1u        /* alpha, beta or sid outside DOMN's [min, max] */
#define CARM_FLAG_NOT_CALIBRATED_VIEW 2u   /* M1 / PER_VIEW: nearest calibrated view farther
                                              than angle_tol_deg: its intrinsics are borrowed */

/* Model kinds, numbered as in the blob. */
typedef enum carm_model_kind {
  CARM_KIND_M1 = 1,
  CARM_KIND_M2 = 2,
  CARM_KIND_M3 = 3,
  CARM_KIND_DUMAY = 4,
  CARM_KIND_PER_VIEW = 5,
  CARM_KIND_FLEX = 6, /* blob 1.1: M2 / M3 with the flex terms of section FLEX */
  CARM__KIND_FORCE_32BIT = 0x7FFFFFFF /* not a kind: 32-bit enum everywhere (carm_info.kind) */
} carm_model_kind;

/* ---- the model ------------------------------------------------------------------------ */

/* A loaded model. The caller allocates it (stack, static, flash-backed RAM); carm_load fills
 * it with copies of everything it needs, so the blob may be freed after loading. It holds no
 * pointers and may be copied with memcpy. Every field is private: read it through the
 * functions below only; the layout changes between versions. */
typedef struct carm_model {
  uint32_t loaded_magic;   /* set last by a successful carm_load */
  uint32_t loaded_check;
  uint32_t kind, flags, image_width, image_height, focal_kind, version_minor;
  uint32_t deg_u, deg_v, deg_pp, n_views, n_table, has_meta; /* deg_pp = max(deg_u, deg_v) */
  uint32_t n_points, n_rejected, seed;
  int64_t created_unix_s;
  /* kinematics, precomputed: R_w_cam(alpha, beta) = (KA + c KB + s KC) Rx(beta) Eac */
  carm_real KA[9], KB[9], KC[9], Eac[9];
  carm_real p[3], q[3], r;   /* q = E0_R p + E0_t */
  /* intrinsics */
  carm_real f_px, sid_cal_mm, k_px_per_mm, delta_mm;
  /* principal-point polynomials: (u0, v0) coefficient pairs in Horner order of degree
   * deg_pp, zero-padded, so that one pass evaluates both */
  carm_real alpha_c, inv_alpha_s, beta_c, inv_beta_s;
  carm_real cuv[CARM_MAX_POLY_TERMS][2];
  /* domain */
  carm_real alpha_min, alpha_max, beta_min, beta_max, sid_min, sid_max;
  carm_real angle_tol, sid_tol;
  carm_real pixel_pitch_mm, uc, vc;  /* uc, vc = ((W - 1) / 2, (H - 1) / 2) */
  /* metadata */
  double rms_px, mean_px, max_px;
  uint8_t dataset_sha256[32];
  char device[CARM_META_STRING_CAPACITY], phantom[CARM_META_STRING_CAPACITY],
      fitter_version[CARM_META_STRING_CAPACITY];
  uint32_t meta_truncated; /* bit 0 device, 1 phantom, 2 fitter_version */
  /* the view table of M1 / PER_VIEW, or the flex terms of FLEX (a flex model has no view
   * table, so they share the storage and sizeof(carm_model) does not grow) */
  union {
    struct {
      carm_real key[CARM_MAX_M1_VIEWS][2]; /* alpha, beta */
      carm_real pp[CARM_MAX_M1_VIEWS][2];  /* u0, v0 */
    } m1;
    struct {
      carm_real key[CARM_MAX_PER_VIEW_VIEWS][3];  /* alpha, beta, sid */
      carm_real cam[CARM_MAX_PER_VIEW_VIEWS][15]; /* f, u0, v0, R (9), t (3) */
    } pv;
    struct {
      uint32_t basis, order; /* 1 POLY, 2 GRAVITY; the basis order */
      uint32_t n_terms;      /* basis terms evaluated: the largest count of a lane */
      uint32_t fused_pp;     /* 1: lanes 9, 10 are PPOL's u0, v0 (the same monomials) */
      /* term-major, so that one pass over the terms updates every lane: coef[j][c] is
       * channel c's coefficient of basis term j, zero past its own count; lanes 9, 10 the
       * u0, v0 coefficients when fused_pp, else zero; lane 11 zero (pads to 12) */
      carm_real coef[CARM_MAX_FLEX_TERMS][CARM__FLEX_LANES];
      carm_real alpha_c, inv_alpha_s, beta_c, inv_beta_s; /* POLY */
      /* GRAVITY: Rot(axis, alpha)^T g_ref = ga + cos(alpha) gb + sin(alpha) gc */
      carm_real ga[3], gb[3], gc[3];
    } flex;
  } table;
} carm_model;

/* Load and validate a blob.
 *
 * Outputs:
 *   m           the model to fill. Not NULL. Need not be initialised. On success it is
 *               marked loaded; on any failure it is zeroed and marked unloaded, so every
 *               later carm_eval on it returns CARM_ERR_NOT_LOADED.
 *   bad_offset  may be NULL. On failure, the byte offset (from the start of the blob) of
 *               the first field found bad: e.g. 0 for the magic, 12 for file_size, size - 4
 *               for the CRC, 16 (section_count) for a missing section, the field itself for
 *               a bad value, the start of the first failing rotation's 9 values. On success 0.
 * Inputs:
 *   blob, size  the complete file (header .. CRC). blob not NULL unless size is 0.
 *               Read only; no alignment needed; not retained.
 *
 * Every rule of docs/blob-format.md section 4 is checked before the model is accepted: size
 * >= 32, magic, version_major == 1 (any minor), file_size == size, CRC, framing, required /
 * forbidden sections per kind, sizes vs counts, limits, finiteness and ranges, reserved
 * fields and bits, rotations. Unknown non-critical sections (a newer minor) are skipped;
 * META is read and validated when present.
 *
 * Returns CARM_OK, CARM_ERR_NULL_ARGUMENT, or one of the blob statuses
 * CARM_ERR_TRUNCATED .. CARM_ERR_LIMIT. */
CARM_WARN_UNUSED CARM_NONNULL(1)
carm_status carm_load(carm_model *m, const void *blob, size_t size, size_t *bad_offset);

/* The geometry at one C-arm position. */
typedef struct carm_pose {
  carm_real K[3][3];   /* [[f, 0, u0], [0, f, v0], [0, 0, 1]], px; FLEX: [[fx, skew, u0],
                          [0, fy, v0], [0, 0, 1]]. A model of a mirrored read-out
                          (carm_info.readout) gives F K, F the image flip: MIRRORED_U
                          [[-fx, -skew, W-1-u0], [0, fy, v0], [0, 0, 1]], MIRRORED_V
                          [[fx, skew, u0], [0, -fy, H-1-v0], [0, 0, 1]]: fx or fy < 0 */
  carm_real R[3][3];   /* world -> camera rotation */
  carm_real t[3];      /* world -> camera translation, mm */
  carm_real P[3][4];   /* K [R | t], unscaled: world mm -> homogeneous px (of the image
                          as read out: F K [R | t] for a mirrored read-out; R, t stay a
                          proper rotation and translation) */
  carm_real source_w[3];          /* X-ray source in the world, mm (= -R^T t) */
  carm_real detector_centre_w[3]; /* detector point under pixel ((W-1)/2, (H-1)/2), mm */
  uint32_t flags;      /* CARM_FLAG_* */
} carm_pose;

/* Evaluate the model at (alpha_deg, beta_deg, sid_mm) (docs/blob-format.md section 5).
 *
 * Output:
 *   out   not NULL; written when CARM_OK is returned; zeroed on CARM_ERR_NONFINITE_RESULT;
 *         left untouched on every other error.
 * Inputs:
 *   m          a model loaded by carm_load; not NULL.
 *   alpha_deg  primary angle, degrees; beta_deg secondary angle, degrees.
 *   sid_mm     console SID, mm. M3 uses it for f = k (sid + delta); FIXED-focal models
 *              (M1, M2, DUMAY with FIXED) only check it; PER_VIEW selects views by it.
 *
 * Edge behaviour:
 *   - Angles / SID outside the calibrated ranges still give a result, with
 *     CARM_FLAG_OUTSIDE_DOMAIN set (extrapolation: trust it less).
 *   - M3 and DUMAY with LINEAR_SID at sid <= -delta (f = k (sid + delta) <= 0; the blob
 *     guarantees sid + delta > 0 over the calibrated SID range, so only far below sid_min)
 *     return CARM_ERR_SID_NOT_CALIBRATED, as for a FIXED model at another SID: no pose.
 *   - M1 (and PER_VIEW) away from a calibrated view: the extrinsics are the model's (M1)
 *     or the nearest view's (PER_VIEW); the principal point (and for PER_VIEW all of K, R,
 *     t) is that of the calibrated view nearest in (alpha, beta), Euclidean in degrees,
 *     lowest index on a tie; CARM_FLAG_NOT_CALIBRATED_VIEW is set when that view is
 *     farther than the blob's angle_tol_deg.
 *   - A mirrored read-out (MODL flag bit 1 or 2, carm_info.readout): K and P are those of
 *     the proper camera times the image flip (carm_pose.K), so that P maps the world to
 *     the image as the detector reads it out; fx (mirrored in u) or fy (in v) is negative.
 *     R, t, source_w and detector_centre_w are the proper camera's. carm_project and
 *     carm_backproject take such a K as it is.
 *   - FLEX: the M2 / M3 pose corrected by the flex terms (docs/blob-format.md 5.9). Where
 *     the focal or aspect terms would make fx or fy <= 0 (only far outside the calibrated
 *     domain, or with absurd coefficients), CARM_ERR_BAD_POSE: no pose with f <= 0.
 *
 * Returns:
 *   CARM_OK
 *   CARM_ERR_NULL_ARGUMENT       m or out is NULL
 *   CARM_ERR_NOT_LOADED          m is not a successfully loaded model (e.g. zeroed)
 *   CARM_ERR_NONFINITE_INPUT     alpha_deg, beta_deg or sid_mm is NaN or infinite
 *   CARM_ERR_SID_NOT_CALIBRATED  FIXED focal and |sid - sid_cal| > sid_tol; LINEAR_SID and
 *                                sid <= -delta; or PER_VIEW and no calibrated view has
 *                                |sid - sid_j| <= sid_tol
 *   CARM_ERR_BAD_POSE            FLEX: fx or fy would be <= 0
 *   CARM_ERR_NONFINITE_RESULT    some output would be infinite or NaN (overflow: only for
 *                                blobs with absurd magnitudes or absurd queries); every
 *                                CARM_OK result is finite
 * Cost: ~740 instructions (M3, degree 4, x86-64 gcc -O3; bench/RESULTS.md), no libm call:
 * the sines and cosines are the runtime's own, in degrees, exact at multiples of 90 deg
 * (within about 1 ulp elsewhere; docs/runtime.md); no loops except the nearest-view search
 * of M1 / PER_VIEW (linear in the number of views). */
CARM_WARN_UNUSED CARM_NONNULL(1, 5)
carm_status carm_eval(const carm_model *m, carm_real alpha_deg, carm_real beta_deg,
                      carm_real sid_mm, carm_pose *out);

/* Project a world point.
 * Output:  uv[2]  pixel (u, v); not NULL; written only on CARM_OK, and then finite.
 * Inputs:  pose   from carm_eval (or filled by the caller); not NULL.
 *          X[3]   world point, mm; not NULL.
 * Computes X_cam = R X + t, then u = fx x / z + s y / z + u0, v = fy y / z + v0 with
 * fx = K[0][0], fy = K[1][1], s = K[0][1] (the skew; 0 but for FLEX) (equal to P X~ in exact
 * arithmetic, with less cancellation in single precision).
 * Returns CARM_OK, CARM_ERR_NULL_ARGUMENT, CARM_ERR_NONFINITE_INPUT (X not finite),
 * CARM_ERR_BAD_POSE (K[0][0] or K[1][1] not finite or 0 (negative is a mirrored read-out),
 * the skew, u0 or v0 not finite,
 * or R or t not finite: e.g. a NaN rotation), CARM_ERR_BEHIND_SOURCE (z <= 0: at or behind the plane
 * through the source parallel to the detector), CARM_ERR_NONFINITE_RESULT (a component
 * of X_cam, or the pixel, overflows: a point near the largest carm_real, e.g. 1e308 mm in
 * double, or one just in front of the source plane and far off its axis). */
CARM_WARN_UNUSED CARM_NONNULL(1, 2, 3)
carm_status carm_project(const carm_pose *pose, const carm_real X[3], carm_real uv[2]);

/* The ray through a pixel.
 * Outputs: origin_w[3]  the source position, mm (= pose->source_w); not NULL.
 *          dir_w[3]     unit direction in the world, pointing from the source towards the
 *                       detector; not NULL. Both written only on CARM_OK, and then finite.
 * Inputs:  pose  not NULL; uv[2] pixel, not NULL (any finite value, also off the image).
 * Returns CARM_OK, CARM_ERR_NULL_ARGUMENT, CARM_ERR_NONFINITE_INPUT, CARM_ERR_BAD_POSE (as
 * for carm_project, or a non-finite source_w), CARM_ERR_NONFINITE_RESULT ((uv - pp) / f
 * overflows: a pixel near 1e308). */
CARM_WARN_UNUSED CARM_NONNULL(1, 2, 3, 4)
carm_status carm_backproject(const carm_pose *pose, const carm_real uv[2], carm_real origin_w[3],
                             carm_real dir_w[3]);

/* ---- metadata ------------------------------------------------------------------------- */

/* The detector read-out a model was calibrated for (carm_info.readout). PROPER: u to the
 * right, v down, as the model's camera. MIRRORED_U: the image is flipped left-right,
 * u' = (W - 1) - u; MIRRORED_V: up-down, v' = (H - 1) - v. */
#define CARM_READOUT_PROPER 0u
#define CARM_READOUT_MIRRORED_U 1u
#define CARM_READOUT_MIRRORED_V 2u

typedef struct carm_info {
  carm_model_kind kind;
  uint32_t version_minor;     /* of the blob loaded */
  uint32_t dewarped;          /* 1 when MODL flag bit 0 is set */
  uint32_t image_width, image_height;
  /* In what was padding before blob 1.2: every other field keeps its offset, and the size. */
  uint32_t readout;           /* CARM_READOUT_*: how the detector is read out (MODL flag
                                 bits 1, 2; blob 1.2). Mirrored: carm_eval's K and P map
                                 to the mirrored image, so K[0][0] (or K[1][1]) < 0 */
  double pixel_pitch_mm;
  double alpha_min_deg, alpha_max_deg, beta_min_deg, beta_max_deg, sid_min_mm, sid_max_mm;
  uint32_t n_views;           /* calibrated views listed in DOMN */
  uint32_t has_meta;          /* 0: no META section; the fields below are then zero / "" */
  int64_t created_unix_s;
  uint8_t dataset_sha256[32];
  double rms_px, mean_px, max_px;
  uint32_t n_points, n_rejected, seed;
  /* NUL-terminated copies of the META strings (valid UTF-8 without NUL: carm_load refuses
   * any other), cut to at most CARM_META_STRING_CAPACITY - 1 bytes at a character boundary;
   * truncated bit 0 device, 1 phantom, 2 version. */
  char device[CARM_META_STRING_CAPACITY];
  char phantom[CARM_META_STRING_CAPACITY];
  char fitter_version[CARM_META_STRING_CAPACITY];
  uint32_t truncated;
} carm_info;

/* Describe a loaded model. info: not NULL, written only on CARM_OK.
 * Returns CARM_OK, CARM_ERR_NULL_ARGUMENT, CARM_ERR_NOT_LOADED. Thread-safe. */
CARM_WARN_UNUSED CARM_NONNULL(1, 2)
carm_status carm_get_info(const carm_model *m, carm_info *info);

/* ---- version of the library linked ------------------------------------------------------ */

/* CARM_VERSION_NUMBER and CARM_VERSION_STRING of the library as it was built: compare them
 * with the header's macros to catch a header / library mismatch. Never NULL. */
unsigned long carm_version(void);
const char *carm_version_string(void);

/* CRC-32 (ISO-HDLC / zlib) of size bytes; crc32("123456789") = 0xCBF43926. data may be NULL
 * only when size is 0. Exposed for writers and tests. */
uint32_t carm_crc32(const void *data, size_t size);

#ifdef __cplusplus
}
#endif

#endif /* CARM_CARM_H */
