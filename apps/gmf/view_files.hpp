// SPDX-License-Identifier: MIT
// `gmf register`'s --src-image / --tgt-image / --src-intrinsics / --tgt-intrinsics read into the
// PairViews a learned method fuses. Every given file is read and checked, whether or not the
// method reads images, so a bad path fails before a registration runs.
#pragma once

#include <string>

#include "gmf/core/pair_views.hpp"
#include "gmf/pipeline/register_pair.hpp"

namespace gmf::app {

struct ViewFiles {
    std::string src_image, tgt_image;            // colour images; empty when not given
    std::string src_intrinsics, tgt_intrinsics;  // camera-intrinsics.txt, each needing its image
};

// FormatError / IoError naming the file; InvalidArgument for intrinsics without their image.
PairViews read_view_files(const ViewFiles& files);

// Images given to a method that does not read them are a warning on stderr, never a silent no-op
// (the user asked for them to matter); a method that fuses the views without both of them is
// InvalidArgument. `auto_chosen`: the method came from `auto` (the warning says so).
void check_views_for_method(const ViewFiles& files, const PairViews& views,
                            const pipeline::RegisterOptions& options, bool auto_chosen);

}  // namespace gmf::app
