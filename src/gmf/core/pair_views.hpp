// SPDX-License-Identifier: MIT
// The camera images of a registration pair, for the estimators that look at them (GMF, spec §3).
// Geometry-only estimators ignore them; a pair without images has both empty.
#pragma once

#include <string>

#include "gmf/core/image.hpp"

namespace gmf {

struct PairViews {
    ColorImage src_image;  // the source fragment's reference view; empty when absent
    ColorImage tgt_image;  // the target fragment's
    // Where they came from (a file name), for error messages; may be empty.
    std::string src_name;
    std::string tgt_name;

    bool has_images() const { return !src_image.empty() && !tgt_image.empty(); }
};

}  // namespace gmf
