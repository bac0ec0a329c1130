// SPDX-License-Identifier: MIT
// Where tests find the shared real data (../shared from the project root, or $GMF_SHARED_DIR), and
// a scratch directory per test.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/geometry/camera.hpp"
#include "gmf/io/rgbd.hpp"

namespace gmf::test {

// ../shared/data/real/<rel>; empty path when the shared folder is absent.
std::filesystem::path real_data(const std::string& rel);
std::filesystem::path reference_data(const std::string& rel);

// The real 7-scenes-redkitchen pair 0/6 (evaluation only, never trained on): fragment 6 is the
// source, fragment 0 the target, each expressed in its reference view's camera (RGB-D frames 300
// and 0, SOURCES.md).
struct RealPair06 {
    PointCloud src, tgt;                     // cloud_bin_6, cloud_bin_0
    Eigen::Matrix4d T_tgt_src;               // gt_T_0_6.txt: p_0 = T p_6
    io::RgbdFrame src_frame, tgt_frame;      // frames 300 and 0
    PinholeIntrinsics K;                     // the frames' camera-intrinsics.txt
    std::filesystem::path frames;            // the rgbd-frames folder (camera-intrinsics.txt)
};
std::filesystem::path real_pair06_dir();     // the fragments' folder
std::filesystem::path real_pair06_frames();  // the frames' folder
// Reads it; check both folders with GMF_REQUIRE_DATA first.
RealPair06 load_real_pair06();
// Putative correspondences on it: each stride-th source point twice, once with its ground-truth
// nearest target point (an inlier where the fragments overlap), once with a scattered target
// point (an outlier).
Correspondences real_pair06_correspondences(const RealPair06& pair, std::size_t stride);

// A fresh, empty directory under the system temp dir, unique to the running test.
std::filesystem::path scratch_dir();

// The path of the built `gmf` executable.
std::string gmf_binary();

// `gmf VERB ARGS` through the shell: its exit code (-1 when it did not exit normally) and its
// stdout + stderr.
struct CliRun {
    int code = -1;
    std::string out;
};
CliRun run_gmf(const std::string& verb, const std::string& args);

// `gmf register ARGS --json FILE` (FILE a fresh temporary): stdout + stderr, and the JSON file's
// text in `json` ("" when the command wrote none, e.g. on an error).
struct RegisterRun : CliRun {
    std::string json;
};
RegisterRun run_register(const std::string& args);

}  // namespace gmf::test

// Skips the test with a message naming the missing path.
#define GMF_REQUIRE_DATA(path)                                                          \
    do {                                                                                \
        if ((path).empty() || !std::filesystem::exists(path)) {                         \
            GTEST_SKIP() << "shared data not found: " << (path).string()                \
                         << " (tests read ../shared/data; set GMF_SHARED_DIR to move it)"; \
        }                                                                               \
    } while (0)
