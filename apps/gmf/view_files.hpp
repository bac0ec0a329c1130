// SPDX-License-Identifier: MIT
// `gmf register`'s --src-image / --tgt-image / --src-intrinsics / --tgt-intrinsics read into the
// PairViews a learned method fuses. Every given file is read and checked, whether or not the
// method reads images, so a bad path fails before a registration runs.
#pragma once

#include <string>

#include "gmf/core/pair_views.hpp"

namespace gmf::app {

struct ViewFiles {
    std::string src_image, tgt_image;            // colour images; empty when not given
    std::string src_intrinsics, tgt_intrinsics;  // camera-intrinsics.txt, each needing its image
};

// FormatError / IoError naming the file; InvalidArgument for intrinsics without their image.
PairViews read_view_files(const ViewFiles& files);

}  // namespace gmf::app
