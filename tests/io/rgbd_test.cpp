// SPDX-License-Identifier: MIT
#include "gmf/io/rgbd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;

// Size and pinhole parameters, compared in one expectation (gtest prints both tuples).
std::tuple<int, int, double, double, double, double> pinhole_of(const PinholeIntrinsics& K) {
    return {K.width, K.height, K.fx, K.fy, K.cx, K.cy};
}

const char* kRedkitchen = "3dmatch_rgbd_7scenes_redkitchen/rgbd-frames";
const char* kToolbox = "3dmatch_rgbd_7scenes_redkitchen/rgbd-frames-png-3dmatch-toolbox";

TEST(Intrinsics, RealFilesAreThe7ScenesDepthCamera) {
    const auto a = gmf::test::real_data(kRedkitchen);
    GMF_REQUIRE_DATA(a);
    for (const auto& dir : {a, gmf::test::real_data(kToolbox)}) {
        const PinholeIntrinsics K = read_intrinsics(dir / "camera-intrinsics.txt");
        EXPECT_EQ(pinhole_of(K), std::make_tuple(640, 480, 585.0, 585.0, 320.0, 240.0)) << dir;
    }
}

TEST(Intrinsics, ParseWriteAndSizeArguments) {
    const PinholeIntrinsics K = parse_intrinsics(
        "\r\n 525.5\t0 319.5\r\n0 +5.2e2 2.395e+002\r\n0 0 1\r\n\r\n", "K.txt", 320, 240);
    EXPECT_EQ(pinhole_of(K), std::make_tuple(320, 240, 525.5, 520.0, 319.5, 239.5));
    const auto path = gmf::test::scratch_dir() / "camera-intrinsics.txt";
    write_intrinsics(path, K);
    const PinholeIntrinsics back = read_intrinsics(path, 320, 240);
    EXPECT_EQ(back.K(), K.K());
    EXPECT_TRUE((throws_with<InvalidArgument>(
        [&] { parse_intrinsics("1 0 0\n0 1 0\n0 0 1\n", "K.txt", 0, 480); },
        {"K.txt", "0x480", "positive"})));
    PinholeIntrinsics bad = K;
    bad.fy = -1;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_intrinsics(path, bad); },
                                              {"camera-intrinsics.txt", "fx, fy > 0"})));
}

TEST(Intrinsics, ErrorsNameFileLineAndProblem) {
    struct Case {
        std::string text;
        std::vector<std::string> parts;
    };
    const std::vector<Case> cases = {
        {"585 0 320\n0 585\n0 0 1\n", {"K.txt", "line 2", "expected 3 numbers", "got 2"}},
        {"585 0 320 1\n0 585 240\n0 0 1\n", {"line 1", "expected 3 numbers", "got 4"}},
        {"585 0 320\n0 585 240\n", {"K.txt", "file ends after 2 of 3 rows"}},
        {"", {"K.txt", "file ends after 0 of 3 rows"}},
        {"585 0 320\n0 585 240\n0 0 1\n0 0 1\n", {"line 4", "unexpected text after"}},
        {"585 0 320\n0 nan 240\n0 0 1\n", {"line 2", "non-finite value 'nan'"}},
        {"585 0 inf\n0 585 240\n0 0 1\n", {"line 1", "non-finite value 'inf'"}},
        {"585 0 320\n0 585 240\n0 0 1e999\n", {"line 3", "not a number: '1e999'"}},
        {"585 0 320\n0 585 2,40\n0 0 1\n", {"line 2", "not a number: '2,40'"}},
        {"585 1 320\n0 585 240\n0 0 1\n", {"K.txt", "skew"}},
        {"585 0 320\n0 585 240\n0 0 2\n", {"K.txt", "not a pinhole K"}},
        {"585 0 320\n0.5 585 240\n0 0 1\n", {"not a pinhole K"}},
        {"0 0 320\n0 585 240\n0 0 1\n", {"K.txt", "focal lengths must be positive", "fx 0"}},
        {"585 0 320\n0 -585 240\n0 0 1\n", {"fy -585"}},
    };
    for (const Case& c : cases) {
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_intrinsics(c.text, "K.txt"); }, c.parts))
            << c.text;
    }
    EXPECT_TRUE((throws_with<IoError>(
        [&] { read_intrinsics(gmf::test::scratch_dir() / "camera-intrinsics.txt"); },
        {"camera-intrinsics.txt", "cannot open"})));
}

TEST(Pose, RealFilesInBothNumberStyles) {
    const auto a = gmf::test::real_data(kRedkitchen);
    GMF_REQUIRE_DATA(a);
    const Eigen::Matrix4d p0 = read_pose(a / "frame-000000.pose.txt");
    EXPECT_EQ(p0(0, 0), 9.093128999999999795e-01);
    EXPECT_EQ(p0(0, 3), -3.404563400000000239e-01);
    EXPECT_EQ(p0(2, 3), 2.965691699999999931e-01);
    EXPECT_EQ(p0.row(3), Eigen::RowVector4d(0, 0, 0, 1));
    // Toolbox style: "9.0709007e-001", tabs, CRLF.
    const Eigen::Matrix4d p8 = read_pose(gmf::test::real_data(kToolbox) / "frame-000008.pose.txt");
    EXPECT_EQ(p8(0, 0), 9.0709007e-001);
    EXPECT_EQ(p8(1, 2), 4.9265359e-002);
    EXPECT_EQ(p8(2, 3), 2.9991144e-001);
    // Real poses drift from orthonormal (7-8 printed digits) but are well within the tolerance.
    EXPECT_TRUE(is_rigid(p0, 1e-3));
    EXPECT_TRUE(is_rigid(p8, 1e-3));
}

TEST(Pose, WriteReadRoundTripIsExact) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
    const Eigen::Matrix4d T = make_transform(R, Eigen::Vector3d(0.1, -2.5, 1.0 / 3.0));
    const auto path = gmf::test::scratch_dir() / "frame-000001.pose.txt";
    write_pose(path, T);
    EXPECT_EQ(read_pose(path), T);
    Eigen::Matrix4d bad = T;
    bad(1, 1) = std::nan("");
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_pose(path, bad); },
                                              {"frame-000001.pose.txt", "not finite"})));
}

TEST(Pose, ErrorsWrongCountsNonFiniteAndNonRigid) {
    const std::string I3 = "1 0 0 0\n0 1 0 0\n0 0 1 0\n";
    struct Case {
        std::string text;
        std::vector<std::string> parts;
    };
    const std::vector<Case> cases = {
        {"1 0 0 0\n0 1 0\n0 0 1 0\n0 0 0 1\n",
         {"p.txt", "line 2", "expected 4 numbers (row 2 of the 4x4 pose)", "got 3"}},
        {"1 0 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", {"line 1", "got 5"}},
        {I3, {"p.txt", "file ends after 3 of 4 rows"}},
        {I3 + "0 0 0 1\n0 0 0 1\n", {"line 5", "unexpected text after the 4x4 pose"}},
        {"1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", {"line 1", "non-finite value 'nan'"}},
        {"1 0 0 0\n0 1 0 0\n0 0 1 -inf\n0 0 0 1\n", {"line 3", "non-finite value '-inf'"}},
        {"1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 x\n", {"line 4", "not a number: 'x'"}},
        {I3 + "0 0 0 2\n", {"p.txt", "last row of the pose must be 0 0 0 1"}},
        {I3 + "0.1 0 0 1\n", {"last row"}},
        // Scaled by 2: R^T R = 4 I.
        {"2 0 0 0\n0 2 0 0\n0 0 2 0\n0 0 0 1\n",
         {"p.txt", "not a rigid pose", "max |R^T R - I| = 3", "det 8"}},
        // Sheared.
        {"1 0.2 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", {"not a rigid pose"}},
        // Mirrored: orthonormal, det -1.
        {"-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", {"not a rigid pose", "det -1"}},
        // Degenerate.
        {"0 0 0 0\n0 0 0 0\n0 0 0 0\n0 0 0 1\n", {"not a rigid pose"}},
    };
    for (const Case& c : cases) {
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_pose(c.text, "p.txt"); }, c.parts))
            << c.text;
    }
    // A rotation printed with 4 digits is still a pose.
    EXPECT_NO_THROW(
        parse_pose("0.7071 -0.7071 0 1\n0.7071 0.7071 0 2\n0 0 1 3\n0 0 0 1\n", "p.txt"));
}

TEST(RgbdFrameOptions, ValidateNamesTheField) {
    RgbdFrameOptions o;
    EXPECT_NO_THROW(o.validate());
    o.depth_scale = 0;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { o.validate(); }, {"depth_scale = 0"})));
    o.depth_scale = 1000;
    o.max_depth = -1;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { o.validate(); }, {"max_depth = -1"})));
    o.max_depth = std::numeric_limits<double>::infinity();
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { o.validate(); }, {"max_depth = inf"})));
}

TEST(RgbdFrame, RealRedkitchenFrames) {
    const auto dir = gmf::test::real_data(kRedkitchen);
    GMF_REQUIRE_DATA(dir);
    EXPECT_EQ(list_frames(dir), (std::vector<int>{0, 25, 300, 325, 350, 375}));
    EXPECT_EQ(list_frames(gmf::test::real_data(kToolbox)), (std::vector<int>{8, 18, 33, 57}));

    const RgbdFrame f = read_rgbd_frame(dir, 0);
    EXPECT_EQ(f.index, 0);
    EXPECT_EQ(f.color.width, 640);
    EXPECT_EQ(f.color.height, 480);
    EXPECT_EQ(f.depth.width, 640);
    EXPECT_EQ(f.depth.height, 480);
    EXPECT_EQ(f.pose_cam_to_world, read_pose(dir / "frame-000000.pose.txt"));
    EXPECT_FLOAT_EQ(f.depth.at(320, 240), 1.382f);  // stored 1382 mm
    const DepthImage raw = read_depth_png(dir / "frame-000000.depth.png");
    EXPECT_EQ(f.depth.data, raw.data);

    RgbdFrameOptions cut;
    cut.max_depth = 2.0;
    const RgbdFrame near = read_rgbd_frame(dir, 0, cut);
    std::size_t cut_count = 0;
    for (std::size_t i = 0; i < raw.data.size(); ++i) {
        if (raw.data[i] > 2.0f) {
            ++cut_count;
            ASSERT_EQ(near.depth.data[i], 0.0f);
        } else {
            ASSERT_EQ(near.depth.data[i], raw.data[i]);
        }
    }
    EXPECT_GT(cut_count, 10000u);  // the kitchen reaches 3.5 m

    // The toolbox copy has PNG colour: the loader takes it.
    const RgbdFrame t = read_rgbd_frame(gmf::test::real_data(kToolbox), 8);
    EXPECT_EQ(t.color.data,
              read_color_image(gmf::test::real_data(kToolbox) / "frame-000008.color.png").data);
}

// A frame folder `dir` (created): colour w x h, depth dw x dh, an identity-rotation pose.
std::filesystem::path make_frame_dir(const std::filesystem::path& dir, int index, int w, int h,
                                     int dw, int dh) {
    std::filesystem::create_directories(dir);
    ColorImage c;
    c.width = w;
    c.height = h;
    for (int i = 0; i < w * h * 3; ++i) c.data.push_back(static_cast<std::uint8_t>(i));
    DepthImage d;
    d.width = dw;
    d.height = dh;
    for (int i = 0; i < dw * dh; ++i) d.data.push_back(i % 5 == 0 ? 0.0f : 0.5f + 0.001f * i);
    const std::string stem = frame_stem(index);
    write_png(dir / (stem + ".color.png"), c);
    write_depth_png(dir / (stem + ".depth.png"), d);
    write_pose(dir / (stem + ".pose.txt"),
               make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 2, 3)));
    return dir;
}

TEST(RgbdFrame, SyntheticFrameAndListing) {
    const auto dir = make_frame_dir(gmf::test::scratch_dir(), 42, 8, 6, 8, 6);
    EXPECT_EQ(frame_stem(42), "frame-000042");
    // Incomplete or differently padded frames are not listed.
    write_file_atomic(dir / "frame-000007.depth.png", read_file(dir / "frame-000042.depth.png"));
    write_file_atomic(dir / "frame-000007.pose.txt", read_file(dir / "frame-000042.pose.txt"));
    write_file_atomic(dir / "frame-5.depth.png", "");
    write_file_atomic(dir / "frame-000003.color.jpg", "");
    write_file_atomic(dir / "frame-000003.depth.png", "");
    write_file_atomic(dir / "frame-000003.pose.txt", "");
    EXPECT_EQ(list_frames(dir), (std::vector<int>{3, 42}));

    RgbdFrameOptions mm;
    const RgbdFrame f = read_rgbd_frame(dir, 42, mm);
    EXPECT_EQ(f.index, 42);
    ASSERT_EQ(f.depth.data.size(), 48u);
    EXPECT_EQ(f.depth.data[0], 0.0f);
    EXPECT_FLOAT_EQ(f.depth.data[7], 0.507f);
    EXPECT_EQ(f.color.data[5], 5);
    EXPECT_EQ(f.pose_cam_to_world(1, 3), 2.0);
    RgbdFrameOptions tum;
    tum.depth_scale = 5000;
    EXPECT_FLOAT_EQ(read_rgbd_frame(dir, 42, tum).depth.data[7], 507.0f / 5000.0f);

    EXPECT_TRUE(
        (throws_with<IoError>([&] { read_rgbd_frame(dir, 9); },
                              {"frame-000009.color.png", "missing", "frame-000009.color.jpg"})));
    std::filesystem::remove(dir / "frame-000042.pose.txt");
    EXPECT_TRUE((throws_with<IoError>([&] { read_rgbd_frame(dir, 42); },
                                      {"frame-000042.pose.txt", "cannot open"})));
    write_file_atomic(dir / "frame-000042.pose.txt", "2 0 0 0\n0 2 0 0\n0 0 2 0\n0 0 0 1\n");
    EXPECT_TRUE((throws_with<FormatError>([&] { read_rgbd_frame(dir, 42); },
                                          {"frame-000042.pose.txt", "not a rigid pose"})));
    EXPECT_TRUE(
        (throws_with<InvalidArgument>([&] { read_rgbd_frame(dir, -1); }, {"frame index -1"})));
    tum.depth_scale = -1;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { read_rgbd_frame(dir, 42, tum); },
                                              {"depth_scale = -1"})));
    EXPECT_TRUE((throws_with<IoError>([&] { list_frames(dir / "nope"); },
                                      {"nope", "cannot list directory"})));
}

TEST(RgbdFrame, DepthOfAnotherSizeThanColourNamesBothFiles) {
    const auto root = gmf::test::scratch_dir();
    const auto dir = make_frame_dir(root / "a", 1, 8, 6, 8, 5);
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { read_rgbd_frame(dir, 1); },
        {"frame-000001.depth.png is 8x5", "frame-000001.color.png is 8x6", "same size"})));
    const auto dir2 = make_frame_dir(root / "b", 2, 6, 8, 8, 6);  // transposed
    EXPECT_TRUE(
        (throws_with<FormatError>([&] { read_rgbd_frame(dir2, 2); }, {"is 8x6", "is 6x8"})));
    // A corrupt depth file inside a frame: the error names it.
    const auto dir3 = make_frame_dir(root / "c", 3, 8, 6, 8, 6);
    const std::string png = read_file(dir3 / "frame-000003.depth.png");
    write_file_atomic(dir3 / "frame-000003.depth.png", png.substr(0, png.size() - 30));
    EXPECT_TRUE((throws_with<FormatError>([&] { read_rgbd_frame(dir3, 3); },
                                          {"frame-000003.depth.png", "cannot read depth PNG"})));
}

}  // namespace
}  // namespace gmf::io
