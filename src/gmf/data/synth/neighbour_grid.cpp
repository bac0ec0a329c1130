// SPDX-License-Identifier: MIT
#include "gmf/data/synth/neighbour_grid.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "gmf/core/error.hpp"

namespace gmf::data::synth {

std::uint64_t NeighbourGrid::key(std::int64_t x, std::int64_t y, std::int64_t z) {
    // 21 bits per axis around an offset: +-10^6 cells, i.e. +-30 km at 3 cm.
    constexpr std::int64_t kOffset = 1 << 20;
    constexpr std::uint64_t kMask = (1u << 21) - 1;
    return (std::uint64_t(x + kOffset) & kMask) << 42 | (std::uint64_t(y + kOffset) & kMask) << 21 |
           (std::uint64_t(z + kOffset) & kMask);
}

NeighbourGrid::NeighbourGrid(const std::vector<Eigen::Vector3d>& points, double radius)
    : radius_(radius) {
    if (!(radius > 0.0 && std::isfinite(radius)))
        throw InvalidArgument("NeighbourGrid: radius = " + std::to_string(radius) +
                              ": must be a finite number > 0");
    inv_cell_ = 1.0 / radius;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(points.size());
    lo_ = Eigen::Vector3d::Constant(1e300);
    hi_ = Eigen::Vector3d::Constant(-1e300);
    for (std::size_t k = 0; k < points.size(); ++k) {
        const Eigen::Vector3d c = (points[k] * inv_cell_).array().floor();
        keyed[k] = {key(std::int64_t(c.x()), std::int64_t(c.y()), std::int64_t(c.z())),
                    std::uint32_t(k)};
        lo_ = lo_.cwiseMin(points[k]);
        hi_ = hi_.cwiseMax(points[k]);
    }
    lo_.array() -= radius;
    hi_.array() += radius;
    std::sort(keyed.begin(), keyed.end());
    points_.reserve(points.size());
    cells_.reserve(points.size() / 2 + 1);
    for (std::size_t k = 0; k < keyed.size();) {
        std::size_t e = k;
        while (e < keyed.size() && keyed[e].first == keyed[k].first) {
            points_.push_back(points[keyed[e].second]);
            ++e;
        }
        cells_.emplace(keyed[k].first, Range{std::uint32_t(k), std::uint32_t(e)});
        k = e;
    }
}

bool NeighbourGrid::has_neighbour(const Eigen::Vector3d& q) const {
    if ((q.array() < lo_.array()).any() || (q.array() > hi_.array()).any()) return false;
    const double r2 = radius_ * radius_;
    const Eigen::Vector3d c = (q * inv_cell_).array().floor();
    const auto cx = std::int64_t(c.x()), cy = std::int64_t(c.y()), cz = std::int64_t(c.z());
    // The query's own cell first: on a surface the nearest point is usually there.
    static constexpr int kOrder[3] = {0, -1, 1};
    for (int dx : kOrder) {
        for (int dy : kOrder) {
            for (int dz : kOrder) {
                const auto it = cells_.find(key(cx + dx, cy + dy, cz + dz));
                if (it == cells_.end()) continue;
                for (std::uint32_t k = it->second.begin; k < it->second.end; ++k) {
                    if ((points_[k] - q).squaredNorm() <= r2) return true;
                }
            }
        }
    }
    return false;
}

}  // namespace gmf::data::synth
