// SPDX-License-Identifier: MIT
// Putative correspondences as text, one per line: "xs ys zs xt yt zt [src_index tgt_index]", '#'
// starts a comment. Six columns is the layout MAC and other tools ship (corr_data.txt), so their
// files read as they are; we write eight so the indices into the clouds survive.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <cstdint>
#include <vector>

#include "gmf/core/correspondences.hpp"

namespace gmf::io {

Correspondences read_correspondences(const std::filesystem::path& path);
Correspondences parse_correspondences(std::string_view text, const std::string& name);
void write_correspondences(const std::filesystem::path& path, const Correspondences& c);

// Ten columns, `gmf register --out-corr`: the eight above (index -1 where the set has none), a
// method's 0/1 inlier flag and its inlier probability (the flag again where it gave none, as a
// classical method). A missing entry of either vector reads as "not an inlier".
void write_scored_correspondences(const std::filesystem::path& path, const Correspondences& c,
                                  const std::vector<std::uint8_t>& inlier_mask,
                                  const std::vector<double>& inlier_probability);

}  // namespace gmf::io
