// SPDX-License-Identifier: MIT
// "Is there a point within r of q?" for a fixed radius, the only question the overlap ratio asks,
// millions of times per scene. A hash of cubic cells of side r answers it exactly by looking at
// the 27 cells around q and stopping at the first hit, several times faster than a k-d tree's
// full nearest-neighbour search.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace gmf::data::synth {

class NeighbourGrid {
   public:
    // Copies `points`; radius > 0 (metres) throws InvalidArgument otherwise.
    NeighbourGrid(const std::vector<Eigen::Vector3d>& points, double radius);

    // True when some point p has ||p - q|| <= radius.
    bool has_neighbour(const Eigen::Vector3d& q) const;

    std::size_t size() const { return points_.size(); }
    double radius() const { return radius_; }

   private:
    struct Range {
        std::uint32_t begin, end;
    };
    static std::uint64_t key(std::int64_t x, std::int64_t y, std::int64_t z);

    double radius_, inv_cell_;
    Eigen::Vector3d lo_, hi_;                // bounding box grown by radius: a quick miss
    std::vector<Eigen::Vector3d> points_;    // sorted by cell
    std::unordered_map<std::uint64_t, Range> cells_;
};

}  // namespace gmf::data::synth
