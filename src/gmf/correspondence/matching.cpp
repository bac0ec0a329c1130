// SPDX-License-Identifier: MIT
#include "gmf/correspondence/matching.hpp"

#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/geometry/descriptor_scan.hpp"

namespace gmf::correspondence {
namespace {

void check_side(const geometry::Keypoints& k, const char* side) {
    if (k.cloud.empty()) {
        throw InvalidArgument(std::string("match_descriptors: the ") + side + " has no keypoints");
    }
    if (std::size_t(k.features.rows()) != k.cloud.size()) {
        throw InvalidArgument(std::string("match_descriptors: the ") + side + " has " +
                              std::to_string(k.features.rows()) + " descriptor rows for " +
                              std::to_string(k.cloud.size()) + " keypoints");
    }
    if (!k.features.allFinite()) {
        throw InvalidArgument(std::string("match_descriptors: the ") + side +
                              " descriptors contain NaN or Inf");
    }
}

}  // namespace

Correspondences match_descriptors(const geometry::Keypoints& src, const geometry::Keypoints& tgt,
                                  const MatchOptions& options) {
    check_side(src, "source");
    check_side(tgt, "target");
    if (src.features.cols() != tgt.features.cols()) {
        throw InvalidArgument("match_descriptors: source descriptors are " +
                              std::to_string(src.features.cols()) + "-d, target descriptors " +
                              std::to_string(tgt.features.cols()) + "-d");
    }
    const auto ns = std::int64_t(src.cloud.size()), nt = std::int64_t(tgt.cloud.size());
    // An exact SIMD scan, not a k-d tree: 33-D trees barely prune (descriptor_scan.hpp).
    const std::vector<std::int64_t> nn =
        geometry::DescriptorScan(tgt.features).nearest(src.features);

    std::vector<std::uint8_t> keep(std::size_t(ns), 1);
    if (options.mutual) {
        // Only targets that some source picked need a backward query.
        std::vector<std::uint8_t> picked(std::size_t(nt), 0);
        for (std::int64_t j : nn) picked[std::size_t(j)] = 1;
        const std::vector<std::int64_t> back =
            geometry::DescriptorScan(src.features).nearest(tgt.features, nullptr, &picked);
        for (std::int64_t i = 0; i < ns; ++i) {
            keep[std::size_t(i)] = back[std::size_t(nn[std::size_t(i)])] == i;
        }
    }

    Correspondences c;
    c.reserve(std::size_t(ns));
    for (std::int64_t i = 0; i < ns; ++i) {
        if (!keep[std::size_t(i)]) continue;
        const std::int64_t j = nn[std::size_t(i)];
        c.src.push_back(src.cloud.points[std::size_t(i)]);
        c.tgt.push_back(tgt.cloud.points[std::size_t(j)]);
        c.src_index.push_back(i);
        c.tgt_index.push_back(j);
    }
    return c;
}

}  // namespace gmf::correspondence
