// SPDX-License-Identifier: MIT
// Plain-text correspondences, one pair per line: "xs ys zs xt yt zt" (metres; MAC's corr_data.txt
// layout). Lets real putative sets from other tools feed the estimators and the tests.
#pragma once

#include <string>

#include "gmf/core/correspondences.hpp"

namespace gmf::correspondence {

// Blank lines and lines starting with '#' are skipped. A missing file throws IoError; a line
// without exactly six finite numbers throws FormatError naming the file and line.
Correspondences read_correspondences_txt(const std::string& path);

}  // namespace gmf::correspondence
