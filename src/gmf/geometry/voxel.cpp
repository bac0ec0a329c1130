// SPDX-License-Identifier: MIT
#include "gmf/geometry/voxel.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"

namespace gmf::geometry {
namespace {

// Voxel coordinates packed into one 64-bit key (21 bits per axis, x in the high bits) make the sort
// a plain integer sort; grids wider than 2^21 voxels per axis fall back to a lexicographic sort.
constexpr std::int64_t kPackedAxisLimit = std::int64_t(1) << 21;

struct Order {
    std::vector<std::uint32_t> index;  // point indices, grouped by voxel, voxels in key order
    std::vector<std::uint32_t> start;  // index into `index` where each voxel begins; one extra end
};

Order sort_into_voxels(const std::vector<std::array<std::int64_t, 3>>& cells, bool packable) {
    const std::size_t n = cells.size();
    Order order;
    order.index.resize(n);
    if (packable) {
        std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
        for (std::size_t i = 0; i < n; ++i) {
            const auto& c = cells[i];
            const std::uint64_t key =
                (std::uint64_t(c[0]) << 42) | (std::uint64_t(c[1]) << 21) | std::uint64_t(c[2]);
            keyed[i] = {key, std::uint32_t(i)};
        }
        std::sort(keyed.begin(), keyed.end());
        for (std::size_t i = 0; i < n; ++i) {
            order.index[i] = keyed[i].second;
            if (i == 0 || keyed[i].first != keyed[i - 1].first)
                order.start.push_back(std::uint32_t(i));
        }
    } else {
        for (std::size_t i = 0; i < n; ++i) order.index[i] = std::uint32_t(i);
        std::sort(order.index.begin(), order.index.end(), [&](std::uint32_t a, std::uint32_t b) {
            return cells[a] != cells[b] ? cells[a] < cells[b] : a < b;
        });
        for (std::size_t i = 0; i < n; ++i) {
            if (i == 0 || cells[order.index[i]] != cells[order.index[i - 1]]) {
                order.start.push_back(std::uint32_t(i));
            }
        }
    }
    order.start.push_back(std::uint32_t(n));
    return order;
}

}  // namespace

PointCloud voxel_down_sample(const PointCloud& cloud, double voxel_size) {
    if (!(voxel_size > 0.0) || !std::isfinite(voxel_size)) {
        throw InvalidArgument("voxel_down_sample: voxel_size = " + std::to_string(voxel_size) +
                              ": must be finite and > 0");
    }
    try {
        validate_point_cloud(cloud, "voxel_down_sample: input cloud");
    } catch (const FormatError& e) {
        throw InvalidArgument(e.what());
    }
    const std::size_t n = cloud.size();
    if (n == 0) return {};
    if (n > std::size_t(UINT32_MAX)) {
        throw InvalidArgument("voxel_down_sample: " + std::to_string(n) +
                              " points: more than 2^32 - 1 are not supported");
    }

    Eigen::Vector3d lo = cloud.points[0], hi = cloud.points[0];
    for (const auto& p : cloud.points) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3d origin = lo.array() - 0.5 * voxel_size;
    const Eigen::Vector3d extent = (hi - origin) / voxel_size;
    if (extent.maxCoeff() > 1e15) {
        throw InvalidArgument("voxel_down_sample: voxel_size = " + std::to_string(voxel_size) +
                              " is too small for a cloud " + std::to_string((hi - lo).maxCoeff()) +
                              " m wide (the grid index would overflow)");
    }
    const bool packable = extent.maxCoeff() < double(kPackedAxisLimit - 1);

    std::vector<std::array<std::int64_t, 3>> cells(n);
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d r = (cloud.points[i] - origin) / voxel_size;
        cells[i] = {std::int64_t(std::floor(r.x())), std::int64_t(std::floor(r.y())),
                    std::int64_t(std::floor(r.z()))};
    }
    const Order order = sort_into_voxels(cells, packable);

    const std::size_t m = order.start.size() - 1;
    PointCloud out;
    out.points.resize(m);
    if (cloud.has_colors()) out.colors.resize(m);
    if (cloud.has_normals()) out.normals.resize(m);
    for (std::size_t v = 0; v < m; ++v) {
        const std::uint32_t b = order.start[v], e = order.start[v + 1];
        const double inv = 1.0 / double(e - b);
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (std::uint32_t k = b; k < e; ++k) sum += cloud.points[order.index[k]];
        out.points[v] = sum * inv;
        if (cloud.has_colors()) {
            Eigen::Vector3d c = Eigen::Vector3d::Zero();
            for (std::uint32_t k = b; k < e; ++k) c += cloud.colors[order.index[k]];
            out.colors[v] = c * inv;
        }
        if (cloud.has_normals()) {
            Eigen::Vector3d s = Eigen::Vector3d::Zero();
            for (std::uint32_t k = b; k < e; ++k) s += cloud.normals[order.index[k]];
            // Opposite normals in one voxel can cancel; the first point's normal is then the most
            // honest unit vector left.
            const double len = s.norm();
            out.normals[v] =
                len > 1e-12 ? Eigen::Vector3d(s / len) : cloud.normals[order.index[b]].normalized();
        }
    }
    return out;
}

}  // namespace gmf::geometry
