// SPDX-License-Identifier: MIT
// What the fuzz targets share: the input as a string_view, and a check that aborts (so libFuzzer
// keeps the input as a crash) when a parser accepted an input but broke one of its promises.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "gmf/core/point_cloud.hpp"

namespace gmf::fuzz {

inline std::string_view as_bytes(const std::uint8_t* data, std::size_t size) {
    return {reinterpret_cast<const char*>(data), size};
}

[[noreturn]] inline void check_failed(const char* what, const char* file, int line) {
    std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", file, line, what);
    std::abort();
}

}  // namespace gmf::fuzz

#define GMF_FUZZ_CHECK(cond) \
    ((cond) ? (void)0 : ::gmf::fuzz::check_failed(#cond, __FILE__, __LINE__))

namespace gmf::fuzz {

// What a cloud reader promises for any cloud it returns: matching lengths, finite points and
// normals, colours in [0, 1].
inline void check_cloud(const PointCloud& c) {
    GMF_FUZZ_CHECK(c.colors.empty() || c.colors.size() == c.size());
    GMF_FUZZ_CHECK(c.normals.empty() || c.normals.size() == c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        GMF_FUZZ_CHECK(c.points[i].allFinite());
        if (c.has_normals()) GMF_FUZZ_CHECK(c.normals[i].allFinite());
        if (c.has_colors())
            GMF_FUZZ_CHECK(c.colors[i].minCoeff() >= 0 && c.colors[i].maxCoeff() <= 1);
    }
}

}  // namespace gmf::fuzz
