// SPDX-License-Identifier: MIT
// Training-time augmentation of one correspondence set (spec §5, PointDSC's 3DMatch loader): a
// random rigid motion of the target (rotation up to 2π about each of the 3 axes, translation up
// to 0.5 m), point noise up to 5 mm on both sides, and a random exchange of source and target.
// Draws come from gmf::Rng, so a seed gives the same augmentation everywhere.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "gmf/core/rng.hpp"

namespace gmf::training {

struct AugmentOptions {
    bool enabled = true;
    double max_rotation = 6.283185307179586;  // rad; Euler angles about x, y, z in [0, this)
    double max_translation = 0.5;             // m; each component uniform in [−this, this]
    double max_noise = 0.005;                 // m; each coordinate of p and q ± up to this
    bool swap = true;                         // exchange source and target with probability ½
    void validate() const;                    // throws InvalidArgument naming the field
};

// R = Rz(γ) Ry(β) Rx(α), α, β, γ uniform in [0, max_rotation); t uniform in the cube ±max_t.
Eigen::Matrix4d random_rigid_transform(Rng& rng, double max_rotation, double max_translation);

// Augments a set in place: src p_i, tgt q_i and T_tgt_src (q ≈ T p) stay consistent: after a
// swap T becomes T⁻¹, after the motion A of the target T becomes A T. The noise is added last,
// so the labels computed afterwards see it, as in the reference. Draws, in this order: swap,
// motion, noise (src then tgt). A disabled augmentation draws nothing. `swapped`, when given, is
// set to whether source and target were exchanged (their images must follow them).
void augment_set(std::vector<Eigen::Vector3d>* src, std::vector<Eigen::Vector3d>* tgt,
                 Eigen::Matrix4d* T_tgt_src, const AugmentOptions& options, Rng& rng,
                 bool* swapped = nullptr);

}  // namespace gmf::training
