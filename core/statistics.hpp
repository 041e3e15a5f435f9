#pragma once
// The one median btfkit reports and thresholds with (rectification and calibration summaries,
// robust outlier limits, the tests' bounds).
#include <cmath>
#include <vector>

namespace btfkit {

// The upper median: element n/2 of the sorted values, so for an even count the larger of the two
// middle ones (not their mean: always one of the values). `if_empty` for no values.
double upper_median(std::vector<double> values, double if_empty = NAN);

}  // namespace btfkit
