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

// Radix-sort digit width: 2^11 counters fit in L1, and a 5 cm grid over a 3DMatch fragment
// (~60^3 cells, 18 key bits) sorts in two passes.
constexpr int kDigitBits = 11;

struct Order {
    std::vector<std::uint32_t> index;  // point indices, grouped by voxel, voxels in key order
    std::vector<std::uint32_t> start;  // index into `index` where each voxel begins; one extra end
};

void mark_starts(Order* order, const std::vector<std::uint64_t>& sorted_keys) {
    for (std::size_t i = 0; i < sorted_keys.size(); ++i) {
        if (i == 0 || sorted_keys[i] != sorted_keys[i - 1])
            order->start.push_back(std::uint32_t(i));
    }
    order->start.push_back(std::uint32_t(sorted_keys.size()));
}

// LSD radix sort of (key, index) by key, stable, so points keep ascending index order within a
// voxel (the order std::sort on (key, index) pairs gave): the same output, in O(n) per digit.
Order radix_sort_into_voxels(std::vector<std::uint64_t> keys, int key_bits) {
    const std::size_t n = keys.size();
    Order order;
    order.index.resize(n);
    for (std::size_t i = 0; i < n; ++i) order.index[i] = std::uint32_t(i);
    std::vector<std::uint64_t> keys2(n);
    std::vector<std::uint32_t> index2(n);
    std::vector<std::size_t> count(std::size_t(1) << kDigitBits);
    const std::uint64_t mask = (std::uint64_t(1) << kDigitBits) - 1;
    for (int shift = 0; shift < key_bits; shift += kDigitBits) {
        std::fill(count.begin(), count.end(), 0);
        for (std::uint64_t k : keys) ++count[(k >> shift) & mask];
        std::size_t sum = 0;
        for (auto& c : count) {
            const std::size_t here = c;
            c = sum;
            sum += here;
        }
        for (std::size_t i = 0; i < n; ++i) {
            const std::size_t to = count[(keys[i] >> shift) & mask]++;
            keys2[to] = keys[i];
            index2[to] = order.index[i];
        }
        keys.swap(keys2);
        order.index.swap(index2);
    }
    mark_starts(&order, keys);
    return order;
}

// Grids too large for one 64-bit cell number (> 2^63 cells): sort the coordinate triples.
Order lexicographic_sort_into_voxels(const std::vector<std::array<std::int64_t, 3>>& cells) {
    const std::size_t n = cells.size();
    Order order;
    order.index.resize(n);
    for (std::size_t i = 0; i < n; ++i) order.index[i] = std::uint32_t(i);
    std::sort(order.index.begin(), order.index.end(), [&](std::uint32_t a, std::uint32_t b) {
        return cells[a] != cells[b] ? cells[a] < cells[b] : a < b;
    });
    for (std::size_t i = 0; i < n; ++i) {
        if (i == 0 || cells[order.index[i]] != cells[order.index[i - 1]]) {
            order.start.push_back(std::uint32_t(i));
        }
    }
    order.start.push_back(std::uint32_t(n));
    return order;
}

int bit_width(std::uint64_t v) {
    int b = 0;
    while (v) {
        ++b;
        v >>= 1;
    }
    return b;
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
    std::array<std::int64_t, 3> dims{};
    for (int a = 0; a < 3; ++a) dims[std::size_t(a)] = std::int64_t(std::floor(extent[a])) + 1;
    // The cell number (x * ny + y) * nz + z orders voxels as (x, y, z) ascending.
    const double cells_total = double(dims[0]) * double(dims[1]) * double(dims[2]);
    const auto cell_of = [&](std::size_t i) {
        const Eigen::Vector3d r = (cloud.points[i] - origin) / voxel_size;
        return std::array<std::int64_t, 3>{std::int64_t(std::floor(r.x())),
                                           std::int64_t(std::floor(r.y())),
                                           std::int64_t(std::floor(r.z()))};
    };
    Order order;
    if (cells_total < 9.2e18) {
        std::vector<std::uint64_t> keys(n);
        for (std::size_t i = 0; i < n; ++i) {
            const auto c = cell_of(i);
            keys[i] = (std::uint64_t(c[0]) * std::uint64_t(dims[1]) + std::uint64_t(c[1])) *
                          std::uint64_t(dims[2]) +
                      std::uint64_t(c[2]);
        }
        const std::uint64_t max_key =
            std::uint64_t(dims[0]) * std::uint64_t(dims[1]) * std::uint64_t(dims[2]) - 1;
        order = radix_sort_into_voxels(std::move(keys), std::max(1, bit_width(max_key)));
    } else {
        std::vector<std::array<std::int64_t, 3>> cells(n);
        for (std::size_t i = 0; i < n; ++i) cells[i] = cell_of(i);
        order = lexicographic_sort_into_voxels(cells);
    }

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
