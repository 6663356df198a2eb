// The physical ranges of a C-arm's inputs, shared by every tool that reads them (the dataset
// reader, carm-detect's angles, the DICOM importer), so that all refuse the same values.
// docs/dataset-format.md, "Physical ranges", states them.
#pragma once

#include <cstddef>

namespace carm::fit {

constexpr double kAlphaMaxAbsDeg = 185;  // primary angle (LAO+), after unwrapping
constexpr double kBetaMaxAbsDeg = 95;    // secondary angle (CRA+)
constexpr double kSidMinMm = 300, kSidMaxMm = 2000;
constexpr double kPixelPitchMinMm = 0.05, kPixelPitchMaxMm = 2.0;
constexpr double kPhantomMaxAbsMm = 5000;  // any phantom coordinate
constexpr double kPhantomMinExtentMm = 1;  // the largest side of the points' box

// "Wrapped" angles: every one in [0, 360) and some above this; unwrapped to (-180, 180].
constexpr double kWrappedAboveDeg = 185;
// "Looks like radians": every motion view's |alpha|, |beta| at most this, not all zero, and
// a spread (max - min of alpha or of beta) of at least kRadiansMinSpread: 29 deg if radians,
// above a console's read-out jitter at one orientation if degrees. Smaller spreads are
// judged from the images by the fit (fitter/init/input_checks.cpp).
constexpr double kRadiansMaxAbs = 3.2;
constexpr double kRadiansMinSpread = 0.5;
// "Phantom in metres": more than this many points inside a box whose largest side is
// below kMetresMaxExtent (a real phantom in mm spans tens of mm at least).
constexpr std::size_t kMetresMinPoints = 6;
constexpr double kMetresMaxExtent = 2;

}  // namespace carm::fit
