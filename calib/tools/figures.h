// rigcal's figures: the gnuplot writer lives in rig_calib
// (rig/calib/figures.h, shared with rigd's end-of-run report); the study
// commands use it under their own namespace.
#pragma once

#include "rig/calib/figures.h"

namespace rig::rigcal {

using calib::Figure;
using calib::gnuplot_available;
using calib::histogram_with_normal;
using calib::Panel;
using calib::Series;
using calib::SeriesStyle;
using calib::write_figure;

}  // namespace rig::rigcal
