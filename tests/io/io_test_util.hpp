// SPDX-License-Identifier: MIT
// Helpers shared by the io tests: "this call throws E and the message says all of these".
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "gmf/core/point_cloud.hpp"
#include "gmf/core/rng.hpp"

namespace gmf::test {

template <typename E, typename F>
::testing::AssertionResult throws_with(F&& f, const std::vector<std::string>& parts) {
    try {
        f();
    } catch (const E& e) {
        const std::string m = e.what();
        for (const std::string& p : parts) {
            if (m.find(p) == std::string::npos) {
                return ::testing::AssertionFailure() << "message \"" << m << "\" lacks \"" << p
                                                     << "\"";
            }
        }
        return ::testing::AssertionSuccess() << m;
    } catch (const std::exception& e) {
        return ::testing::AssertionFailure() << "wrong exception type, message: " << e.what();
    }
    return ::testing::AssertionFailure() << "no exception";
}

// A random cloud with colours that are exact multiples of 1/255 (so uchar files round-trip them
// exactly) and unit normals.
inline PointCloud random_cloud(std::size_t n, std::uint64_t seed, bool colors = true,
                               bool normals = true) {
    Rng rng(seed);
    PointCloud c;
    for (std::size_t i = 0; i < n; ++i) {
        c.points.emplace_back(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(0, 10));
        if (colors) {
            c.colors.emplace_back(double(rng.index(256)) / 255.0, double(rng.index(256)) / 255.0,
                                  double(rng.index(256)) / 255.0);
        }
        if (normals) {
            Eigen::Vector3d v(rng.normal(), rng.normal(), rng.normal());
            c.normals.push_back(v.normalized());
        }
    }
    return c;
}

inline Eigen::Vector3d as_float(const Eigen::Vector3d& v) { return gmf::rounded_to_float(v); }

}  // namespace gmf::test
