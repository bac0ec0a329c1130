// SPDX-License-Identifier: MIT
// Furniture as lists of boxes in a local frame: x along the width [0, W], y from the back (y = 0,
// against a wall) to the front (y = D), z up from the floor. A template is drawn once and may be
// placed several times with different paint: that is how a scene gets the identical-geometry,
// different-texture rows GMF is about.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "gmf/core/rng.hpp"
#include "gmf/data/synth/mesh.hpp"

namespace gmf::data::synth {

// Which material of an instance's palette a part wears.
enum class Slot { kBody = 0, kFront = 1, kDetail = 2, kBase = 3, kContent = 4 };
constexpr int kSlotCount = 5;

struct Part {
    Eigen::Vector3d lo;  // local metres
    Eigen::Vector3d hi;
    Slot slot = Slot::kBody;
};

enum class FurnitureKind { kCabinet, kShelf, kTable, kDesk, kChair, kSofa, kBoxes, kPillar };

struct FurnitureTemplate {
    FurnitureKind kind = FurnitureKind::kBoxes;
    Eigen::Vector3d size = Eigen::Vector3d::Zero();  // W, D, H of the footprint box (metres)
    std::vector<Part> parts;
};

// A random template of `kind`; `ceiling` bounds heights (pillars reach it).
FurnitureTemplate make_furniture(FurnitureKind kind, double ceiling, Rng& rng);

// The local bounding box of the template's parts (it can exceed `size`: a desk's clutter stands on
// its top, a cabinet's top overhangs its body).
Eigen::AlignedBox3d part_bounds(const FurnitureTemplate& t);

// Adds the template's boxes to `mesh`: `pose` maps local to world and palette[slot] is the
// material index of each slot.
void place_furniture(const FurnitureTemplate& t, const Eigen::Isometry3d& pose,
                     const std::vector<int>& palette, Mesh& mesh);

}  // namespace gmf::data::synth
