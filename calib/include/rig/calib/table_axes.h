// The turntable's three axes, indexed as in table.csv and table_C_bn.
#pragma once

namespace rig::calib {

inline constexpr int kNumAxes = 3;
/// Axis index: outer = 0, middle = 1, inner = 2 (the order of table.csv).
enum Axis : int { outer = 0, middle = 1, inner = 2 };

}  // namespace rig::calib
