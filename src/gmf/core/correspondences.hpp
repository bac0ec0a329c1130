// SPDX-License-Identifier: MIT
// Putative correspondences (p_i, q_i): the N x 6 input of every outlier-rejection method (spec §1).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace gmf {

struct Correspondences {
    std::vector<Eigen::Vector3d> src;     // p_i, in the source frame, metres
    std::vector<Eigen::Vector3d> tgt;     // q_i, in the target frame, metres
    std::vector<std::int64_t> src_index;  // index into the source cloud; empty if unknown
    std::vector<std::int64_t> tgt_index;  // index into the target cloud; empty if unknown

    std::size_t size() const { return src.size(); }
    bool empty() const { return src.empty(); }
    void reserve(std::size_t n) {
        src.reserve(n);
        tgt.reserve(n);
    }
};

// Throws InvalidArgument naming `what` when src/tgt lengths differ, an index array has another
// length, or a coordinate is not finite.
void validate_correspondences(const Correspondences& c, const char* what);

// The subset at `indices`, in that order (indices are checked).
Correspondences select(const Correspondences& c, const std::vector<std::size_t>& indices);

}  // namespace gmf
