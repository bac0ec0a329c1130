// SPDX-License-Identifier: MIT
#include "gmf/evaluation/correspondence_render.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "test_data.hpp"

using namespace gmf;
using namespace gmf::evaluation;

namespace {

ColorImage flat(int w, int h, std::uint8_t grey) {
    ColorImage img;
    img.width = w;
    img.height = h;
    img.data.assign(std::size_t(w) * h * 3, grey);
    return img;
}

PinholeIntrinsics intrinsics(int w, int h, double f, double cx, double cy) {
    PinholeIntrinsics K;
    K.width = w;
    K.height = h;
    K.fx = K.fy = f;
    K.cx = cx;
    K.cy = cy;
    return K;
}

// The camera-frame point at depth z that projects onto pixel (u, v).
Eigen::Vector3d at_pixel(const PinholeIntrinsics& K, double u, double v, double z) {
    return {(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z};
}

bool is(const ColorImage& img, int x, int y, const Rgb& c) {
    const std::uint8_t* p = img.at(x, y);
    return p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
}

std::size_t count(const ColorImage& img, const Rgb& c, int* min_y = nullptr, int* max_y = nullptr) {
    std::size_t n = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            if (is(img, x, y, c)) {
                ++n;
                if (min_y) *min_y = std::min(*min_y, y);
                if (max_y) *max_y = std::max(*max_y, y);
            }
    return n;
}

struct Scene2D {
    ColorImage src = flat(100, 80, 100), tgt = flat(120, 60, 150);
    CameraView sv{intrinsics(100, 80, 100, 50, 40)}, tv{intrinsics(120, 60, 100, 60, 30)};
    Correspondences c;
    std::vector<std::uint8_t> inliers;
    Render2DOptions o;
    Scene2D() {
        const auto add = [&](Eigen::Vector3d p, Eigen::Vector3d q, bool in) {
            c.src.push_back(p);
            c.tgt.push_back(q);
            inliers.push_back(in);
        };
        add(at_pixel(sv.K, 20, 30, 2.0), at_pixel(tv.K, 40, 30, 1.0), true);    // row 30
        add(at_pixel(sv.K, 10, 70, 1.5), at_pixel(tv.K, 10, 50, 3.0), false);   // slanted
        add(at_pixel(sv.K, 20, 20, -1.0), at_pixel(tv.K, 20, 20, 1.0), true);   // behind
        add(at_pixel(sv.K, 30, 30, 1.0), at_pixel(tv.K, 130, 30, 1.0), false);  // u > 119.5
        add(at_pixel(sv.K, 30, 30, -1.0), at_pixel(tv.K, 130, 30, 1.0), true);  // both: behind
        o.dim = 0;
        o.lines.endpoint_radius = 0;
    }
};

}  // namespace

TEST(CorrespondenceRender, TwoDLinesLandOnTheExpectedPixels) {
    Scene2D s;
    const auto r = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(r.image.width, 100 + 8 + 120);
    EXPECT_EQ(r.image.height, 80);  // the taller photo
    EXPECT_EQ(r.target_offset_x, 108);
    EXPECT_EQ(r.inliers_drawn, 1u);
    EXPECT_EQ(r.outliers_drawn, 1u);
    EXPECT_EQ(r.behind_camera, 2u);
    EXPECT_EQ(r.outside_image, 1u);
    ASSERT_EQ(r.lines.size(), 2u);
    EXPECT_FALSE(r.lines[0].inlier);  // outliers first, inliers on top
    EXPECT_NEAR(r.lines[1].to.x(), 148.0, 1e-9);
    EXPECT_NEAR(r.lines[1].to.y(), 30.0, 1e-9);
    // Inlier: (20, 30) -> (108 + 40, 30), one row: 129 green pixels, all on row 30.
    int lo = 1000, hi = -1;
    EXPECT_EQ(count(r.image, s.o.lines.inlier_color, &lo, &hi), 129u);
    EXPECT_EQ(lo, 30);
    EXPECT_EQ(hi, 30);
    // Outlier: (10, 70) -> (118, 50): max(108, 20) + 1 red pixels, both ends included.
    EXPECT_EQ(count(r.image, s.o.lines.outlier_color), 109u);
    EXPECT_TRUE(is(r.image, 10, 70, s.o.lines.outlier_color));
    EXPECT_TRUE(is(r.image, 118, 50, s.o.lines.outlier_color));
    // The photos where no line passes, and the background below the shorter one.
    EXPECT_TRUE(is(r.image, 5, 5, {100, 100, 100}));
    EXPECT_TRUE(is(r.image, 115, 5, {150, 150, 150}));
    EXPECT_TRUE(is(r.image, 200, 70, s.o.background));
    EXPECT_TRUE(is(r.image, 104, 5, s.o.background));  // the gap

    // A 3-px line covers 3 rows and one pixel more at each end.
    s.o.lines.line_width = 3;
    const auto w = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(count(w.image, s.o.lines.inlier_color), 131u * 3);
    // Hidden classes are counted, not drawn; dimming darkens the photos.
    s.o.lines.line_width = 1;
    s.o.lines.draw_outliers = false;
    s.o.dim = 0.5;
    const auto h = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(h.outliers_drawn, 0u);
    EXPECT_EQ(h.hidden_class, 1u);
    EXPECT_EQ(count(h.image, s.o.lines.outlier_color), 0u);
    EXPECT_TRUE(is(h.image, 5, 5, {50, 50, 50}));
}

namespace {

// 50 drawable diagonal lines, correspondence k an inlier when is_inlier(k).
template <class IsInlier>
Scene2D diagonal_lines(IsInlier is_inlier) {
    Scene2D s;
    s.c = {};
    s.inliers.clear();
    for (int k = 0; k < 50; ++k) {
        s.c.src.push_back(at_pixel(s.sv.K, 10 + k, 5 + k, 1.0));
        s.c.tgt.push_back(at_pixel(s.tv.K, 5 + k, 5 + k, 2.0));
        s.inliers.push_back(is_inlier(k));
    }
    return s;
}

}  // namespace

TEST(CorrespondenceRender, SubsamplingIsDeterministicAndBounded) {
    Scene2D s = diagonal_lines([](int k) { return k % 3 == 0; });
    s.o.lines.max_lines = 10;
    s.o.lines.seed = 7;
    const auto a = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    const auto b = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(a.lines.size(), 10u);
    EXPECT_EQ(a.not_sampled, 40u);
    EXPECT_EQ(a.inliers_drawn + a.outliers_drawn, 10u);
    EXPECT_EQ(a.image.data, b.image.data);
    std::set<std::size_t> ia, ic;
    for (const auto& l : a.lines) ia.insert(l.index);
    EXPECT_EQ(ia.size(), 10u);
    s.o.lines.seed = 8;
    const auto c = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    for (const auto& l : c.lines) ic.insert(l.index);
    EXPECT_NE(ia, ic);
    s.o.lines.max_lines = 0;  // all
    EXPECT_EQ(render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o).lines.size(),
              50u);
}

// A pair at a low inlier ratio: a plain sample of 10 of 50 lines holds ~1 inlier, a balanced one
// 5 of each; a class with too few lends its share to the other.
TEST(CorrespondenceRender, BalancedSampleShowsTheRareClass) {
    Scene2D s = diagonal_lines([](int k) { return k % 10 == 0; });  // 5 inliers
    s.o.lines.max_lines = 10;
    s.o.lines.balance_classes = true;
    const auto a = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(a.inliers_drawn, 5u);
    EXPECT_EQ(a.outliers_drawn, 5u);
    EXPECT_EQ(a.not_sampled, 40u);
    s.o.lines.max_lines = 14;  // 7 each asked, 5 inliers exist: 9 outliers
    const auto b = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(b.inliers_drawn, 5u);
    EXPECT_EQ(b.outliers_drawn, 9u);
    EXPECT_EQ(b.lines.size(), 14u);
    for (std::size_t k = 0; k < s.inliers.size(); ++k) s.inliers[k] = k % 2;  // both classes plenty
    const auto c = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(c.inliers_drawn, 7u);
    EXPECT_EQ(c.outliers_drawn, 7u);
    EXPECT_EQ(c.not_sampled, 36u);
}

// Per-line colours (a method's weights) replace the class colours on the same lines.
TEST(CorrespondenceRender, LineColoursFollowEachCorrespondence) {
    Scene2D s;
    const Rgb a = {10, 20, 30}, b = {40, 50, 60};
    s.o.lines.line_colors = {a, b, a, a, a};
    const auto r = render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o);
    EXPECT_EQ(count(r.image, a), 129u);  // the inlier's line, as before but in its own colour
    EXPECT_EQ(count(r.image, b), 109u);  // the outlier's
    EXPECT_EQ(count(r.image, s.o.lines.inlier_color), 0u);
    s.o.lines.line_colors.pop_back();
    EXPECT_THROW(render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o),
                 InvalidArgument);
    // viridis: its ends and middle, clamped outside [0, 1], grey for NaN.
    EXPECT_EQ(weight_color(0.0), (Rgb{68, 1, 84}));
    EXPECT_EQ(weight_color(1.0), (Rgb{253, 231, 37}));
    EXPECT_EQ(weight_color(0.5), (Rgb{33, 144, 141}));
    EXPECT_EQ(weight_color(0.0625), (Rgb{70, 23, 103}));  // halfway between the first two stops
    EXPECT_EQ(weight_color(-3.0), weight_color(0.0));
    EXPECT_EQ(weight_color(7.0), weight_color(1.0));
    EXPECT_EQ(weight_color(std::nan("")), (Rgb{128, 128, 128}));
}

TEST(CorrespondenceRender, TwoDRejectsBadInput) {
    Scene2D s;
    std::vector<std::uint8_t> short_mask(2, 1);
    EXPECT_THROW(render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, short_mask, s.o),
                 InvalidArgument);
    CameraView wrong{intrinsics(640, 480, 585, 320, 240)};
    EXPECT_THROW(render_correspondences_2d(s.src, wrong, s.tgt, s.tv, s.c, s.inliers, s.o),
                 InvalidArgument);
    EXPECT_THROW(render_correspondences_2d(ColorImage{}, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o),
                 InvalidArgument);
    s.o.lines.line_width = 0;
    EXPECT_THROW(render_correspondences_2d(s.src, s.sv, s.tgt, s.tv, s.c, s.inliers, s.o),
                 InvalidArgument);
}

namespace {

PointCloud grid(double half, double step, double z) {
    PointCloud c;
    const int n = int(std::lround(2 * half / step));
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) c.points.emplace_back(-half + i * step, -half + j * step, z);
    return c;
}

bool orange(const ColorImage& img, const Eigen::Vector2d& uv) {  // the source's hue
    const std::uint8_t* p = img.at(int(std::floor(uv.x() + 0.5)), int(std::floor(uv.y() + 0.5)));
    return p[0] > p[2] + 40;
}
bool blue(const ColorImage& img, const Eigen::Vector2d& uv) {
    const std::uint8_t* p = img.at(int(std::floor(uv.x() + 0.5)), int(std::floor(uv.y() + 0.5)));
    return p[2] > p[0] + 40;
}

}  // namespace

TEST(CorrespondenceRender, ThreeDZBufferFramingAndLines) {
    const PointCloud tgt = grid(1.0, 0.1, 2.0);  // 21 x 21 at z = 2
    const PointCloud src = grid(0.5, 0.1, 1.0);  // 11 x 11 at z = 1, nearer the viewer
    Correspondences c;
    c.src = {{-0.5, -0.5, 1.0}, {0.5, 0.5, 1.0}};
    c.tgt = {{1.0, -1.0, 2.0}, {-1.0, 1.0, 2.0}};
    const std::vector<std::uint8_t> in = {1, 0};
    Render3DOptions o;
    o.width = o.height = 200;
    o.perspective = false;
    o.view_direction = {0, 0, 1};
    o.lines.line_width = 3;  // covers the rounded midpoint of any line
    const auto r = render_correspondences_3d(src, tgt, Eigen::Matrix4d::Identity(), c, in, o);
    EXPECT_EQ(r.image.width, 200);
    EXPECT_EQ(r.inliers_drawn, 1u);
    EXPECT_EQ(r.outliers_drawn, 1u);
    EXPECT_EQ(r.outside_image, 0u);
    // Orthographic, 4% margins: the target's corners sit 9 px inside the image.
    Eigen::Vector2d uv;
    ASSERT_TRUE(r.camera.project({-1.0, -1.0, 2.0}, &uv));
    EXPECT_NEAR(uv.x(), 8.5, 1e-6);
    EXPECT_NEAR(uv.y(), 8.5, 1e-6);
    // Midpoints of the lines: green and red.
    ASSERT_TRUE(r.camera.project({0.25, -0.75, 1.5}, &uv));
    EXPECT_TRUE(is(r.image, int(std::floor(uv.x() + 0.5)), int(std::floor(uv.y() + 0.5)),
                   o.lines.inlier_color));
    ASSERT_TRUE(r.camera.project({-0.25, 0.75, 1.5}, &uv));
    EXPECT_TRUE(is(r.image, int(std::floor(uv.x() + 0.5)), int(std::floor(uv.y() + 0.5)),
                   o.lines.outlier_color));
    // Z-buffer: where both clouds project, the nearer source shows; elsewhere the target.
    ASSERT_TRUE(r.camera.project({0.0, 0.0, 1.0}, &uv));
    EXPECT_TRUE(orange(r.image, uv));
    ASSERT_TRUE(r.camera.project({0.9, -0.9, 2.0}, &uv));
    EXPECT_TRUE(blue(r.image, uv));
    // Move the source behind the target: now the target wins, though the source is drawn last.
    PointCloud far_src = grid(0.5, 0.1, 3.0);
    const auto b = render_correspondences_3d(far_src, tgt, Eigen::Matrix4d::Identity(), {}, {}, o);
    ASSERT_TRUE(b.camera.project({0.0, 0.0, 2.0}, &uv));
    EXPECT_TRUE(blue(b.image, uv));
    ASSERT_TRUE(b.camera.project({0.0, 0.0, 3.0}, &uv));  // same pixel in orthographic
    EXPECT_TRUE(blue(b.image, uv));
    // The transform moves the source: +0.7 m in x puts its centre on a target-only pixel.
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(0, 3) = 0.7;
    const auto t = render_correspondences_3d(src, tgt, T, {}, {}, o);
    ASSERT_TRUE(t.camera.project({0.7, 0.0, 1.0}, &uv));
    EXPECT_TRUE(orange(t.image, uv));
    ASSERT_TRUE(t.camera.project({-0.9, 0.0, 2.0}, &uv));
    EXPECT_TRUE(blue(t.image, uv));
}

TEST(CorrespondenceRender, ThreeDPerspectiveFramesEverythingAndSeparationShowsLines) {
    const PointCloud cloud = grid(1.0, 0.1, 2.0);
    Correspondences c;
    for (std::size_t k = 0; k < cloud.size(); k += 40) {
        c.src.push_back(cloud.points[k]);
        c.tgt.push_back(cloud.points[k]);
    }
    const std::vector<std::uint8_t> in(c.size(), 1);
    Render3DOptions o;
    o.width = 320;
    o.height = 240;
    const auto r = render_correspondences_3d(cloud, cloud, Eigen::Matrix4d::Identity(), c, in, o);
    double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
    for (const auto& p : cloud.points) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(r.camera.project(p, &uv)) << p.transpose();
        umin = std::min(umin, uv.x());
        umax = std::max(umax, uv.x());
        vmin = std::min(vmin, uv.y());
        vmax = std::max(vmax, uv.y());
    }
    // Tight framing: the cloud fills the image in at least one direction (margins 4%).
    EXPECT_TRUE(umax - umin > 0.85 * 320 || vmax - vmin > 0.85 * 240)
        << umin << ".." << umax << " x " << vmin << ".." << vmax;
    for (const auto& l : r.lines) EXPECT_LT((l.to - l.from).norm(), 1e-6);  // overlaid: length 0

    o.separation = 1.0;
    const auto s = render_correspondences_3d(cloud, cloud, Eigen::Matrix4d::Identity(), c, in, o);
    ASSERT_EQ(s.lines.size(), c.size());
    for (const auto& l : s.lines) EXPECT_GT((l.to - l.from).norm(), 0.25 * 320);
    EXPECT_EQ(
        s.image.data,
        render_correspondences_3d(cloud, cloud, Eigen::Matrix4d::Identity(), c, in, o).image.data);
    Eigen::Matrix4d bad = Eigen::Matrix4d::Identity();
    bad(0, 3) = NAN;
    EXPECT_THROW(render_correspondences_3d(cloud, cloud, bad, c, in, o), InvalidArgument);
    o.fov_deg = 0;
    EXPECT_THROW(render_correspondences_3d(cloud, cloud, Eigen::Matrix4d::Identity(), c, in, o),
                 InvalidArgument);
}

// Real pair: 3DMatch redkitchen fragments 0 and 6 are expressed in the camera frames of RGB-D
// frames 0 and 300 (SOURCES.md), so a fragment point projected with K must land on a pixel whose
// measured depth is the point's z.
TEST(CorrespondenceRender, RealPairProjectsOntoItsOwnPhotos) {
    GMF_REQUIRE_DATA(test::real_pair06_dir());
    GMF_REQUIRE_DATA(test::real_pair06_frames());
    const test::RealPair06 pair = test::load_real_pair06();
    const CameraView view{pair.K};

    const Correspondences c = test::real_pair06_correspondences(pair, 20);
    const auto labels = correspondence::inlier_labels(c, pair.T_tgt_src, 0.10);
    Render2DOptions o;
    o.lines.endpoint_radius = 1;
    const auto r = render_correspondences_2d(pair.src_frame.color, view, pair.tgt_frame.color, view,
                                             c, labels, o);
    const std::size_t drawn = r.inliers_drawn + r.outliers_drawn;
    EXPECT_EQ(drawn + r.behind_camera + r.outside_image, c.size());
    EXPECT_EQ(r.behind_camera, 0u);  // fused in front of their reference camera
    EXPECT_GT(double(drawn), 0.5 * double(c.size())) << drawn << " of " << c.size();
    EXPECT_GT(r.inliers_drawn, 50u);
    // Measured depth at both ends of each drawn line against the points' z. A fused fragment also
    // holds surfaces its reference frame does not see (occluded there), so not every end agrees;
    // the median one must, to sensor precision.
    std::vector<double> err;
    for (const auto& l : r.lines) {
        const int su = int(std::floor(l.from.x() + 0.5)), sv = int(std::floor(l.from.y() + 0.5));
        const int tu = int(std::floor(l.to.x() + 0.5)) - r.target_offset_x,
                  tv = int(std::floor(l.to.y() + 0.5));
        for (const auto& [d, z] :
             {std::pair{pair.src_frame.depth.at(su, sv), c.src[l.index].z()},
              std::pair{pair.tgt_frame.depth.at(tu, tv), c.tgt[l.index].z()}}) {
            if (d > 0) err.push_back(std::abs(d - z));
        }
    }
    ASSERT_GT(err.size(), drawn);
    std::sort(err.begin(), err.end());
    const double median = err[err.size() / 2];
    const double within =
        double(std::lower_bound(err.begin(), err.end(), 0.05) - err.begin()) / double(err.size());
    EXPECT_LT(median, 0.02);  // 1.0 cm measured; Kinect depth noise at 2-3 m
    EXPECT_GT(within, 0.75);
    std::printf(
        "[real 2-D] %zu correspondences: %zu inlier + %zu outlier lines, %zu outside; "
        "|depth - z| at %zu ends: median %.4f m, %.1f%% < 5 cm\n",
        c.size(), r.inliers_drawn, r.outliers_drawn, r.outside_image, err.size(), median,
        100 * within);
    // A wrong camera frame (the other fragment's pose) breaks it: the check can fail.
    CameraView moved = view;
    moved.T_cam_cloud = pair.T_tgt_src;
    const auto m = render_correspondences_2d(pair.src_frame.color, moved, pair.tgt_frame.color,
                                             view, c, labels, o);
    std::vector<double> merr;
    for (const auto& l : m.lines) {
        const int su = int(std::floor(l.from.x() + 0.5)), sv = int(std::floor(l.from.y() + 0.5));
        const double d = pair.src_frame.depth.at(su, sv);
        if (d > 0) merr.push_back(std::abs(d - apply(pair.T_tgt_src, c.src[l.index]).z()));
    }
    ASSERT_FALSE(merr.empty());
    std::nth_element(merr.begin(), merr.begin() + long(merr.size() / 2), merr.end());
    EXPECT_GT(merr[merr.size() / 2], 0.05);

    // 3-D, side by side under the ground truth; written and read back as PNG.
    Render3DOptions o3;
    o3.width = 480;
    o3.height = 360;
    o3.separation = 0.6;
    o3.lines.max_lines = 150;
    const auto r3 = render_correspondences_3d(pair.src, pair.tgt, pair.T_tgt_src, c, labels, o3);
    const auto path = test::scratch_dir() / "pair_0_6_3d.png";
    io::write_png(path, r3.image);
    const ColorImage back = io::read_color_image(path);
    EXPECT_EQ(back.data, r3.image.data);
    std::size_t src_px = 0, tgt_px = 0;
    for (int y = 0; y < back.height; ++y)
        for (int x = 0; x < back.width; ++x) {
            src_px += orange(back, Eigen::Vector2d(double(x), double(y)));
            tgt_px += blue(back, Eigen::Vector2d(double(x), double(y)));
        }
    EXPECT_GT(src_px, 5000u);
    EXPECT_GT(tgt_px, 5000u);
    EXPECT_GT(count(back, o3.lines.inlier_color), 500u);
    EXPECT_EQ(r3.inliers_drawn + r3.outliers_drawn, 150u);
}
