// SPDX-License-Identifier: MIT
// The renderer and the depth-sensor model on scenes whose answer is known: a frontal plane at a
// known distance, a tilted plane, a step between two planes.
#include "gmf/data/synth/sensor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/fragment.hpp"
#include "gmf/data/synth/raster.hpp"

namespace synth = gmf::data::synth;

namespace {

// Nguyen et al.'s axial sigma, the model sensor.hpp documents.
double kinect_sigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

// A scene holding one quad (corners in camera = world coordinates: the camera is the identity).
synth::Scene quad_scene(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                        const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
    synth::Scene s;
    s.materials.push_back(synth::Material{});
    s.mesh.add_quad(p0, p1, p2, p3, 0);
    return s;
}

synth::Scene frontal_plane(double z) {
    return quad_scene({-20, -20, z}, {20, -20, z}, {20, 20, z}, {-20, 20, z});
}

synth::SensorOptions no_dropout() {
    synth::SensorOptions o;
    o.hole_rate = 0;
    o.pixel_dropout = 0;
    o.edge_dropout = 0;
    return o;
}

struct Stats {
    double mean = 0, sd = 0, valid = 0;
};

Stats depth_error(const gmf::DepthImage& d, double truth) {
    double s = 0, s2 = 0;
    int n = 0;
    for (float z : d.data) {
        if (z <= 0) continue;
        s += z - truth;
        s2 += (z - truth) * (z - truth);
        ++n;
    }
    Stats st;
    st.valid = double(n) / double(d.data.size());
    if (n == 0) return st;
    st.mean = s / n;
    st.sd = std::sqrt(std::max(0.0, s2 / n - st.mean * st.mean));
    return st;
}

const gmf::PinholeIntrinsics kK = synth::scaled_kinect_intrinsics(160, 120);
const Eigen::Matrix4d kI = Eigen::Matrix4d::Identity();

// A scene rendered once by the test camera (kK at the identity pose), then sensed as often as a
// test asks, each time with the next draws of one seeded generator.
struct SensedScene {
    SensedScene(synth::Scene s, std::uint64_t seed)
        : scene(std::move(s)), buffers(synth::rasterize(scene.mesh, kK, kI)), rng(seed) {}
    gmf::DepthImage depth(const synth::SensorOptions& o) {
        return synth::simulate_depth(scene, buffers, kK, kI, o, rng);
    }
    synth::Scene scene;
    synth::RenderBuffers buffers;
    gmf::Rng rng;
};

}  // namespace

TEST(Raster, FrontalPlaneRendersItsExactDepthEverywhere) {
    const synth::Scene s = frontal_plane(2.0);
    const synth::RenderBuffers b = synth::rasterize(s.mesh, kK, kI);
    for (std::size_t i = 0; i < b.depth.size(); ++i) {
        ASSERT_NEAR(b.depth[i], 2.0, 1e-6) << "pixel " << i;
        ASSERT_EQ(b.surface[i], 0);
    }
}

TEST(Raster, TiltedPlaneBackProjectsOntoThePlane) {
    // The plane z = 1.5 + 0.5 x, seen through every pixel (perspective-correct interpolation).
    auto z = [](double x) { return 1.5 + 0.5 * x; };
    const synth::Scene s = quad_scene({-2, -2, z(-2)}, {2, -2, z(2)}, {2, 2, z(2)}, {-2, 2, z(-2)});
    const synth::RenderBuffers b = synth::rasterize(s.mesh, kK, kI);
    double worst = 0;
    for (int y = 0; y < b.height; ++y) {
        for (int x = 0; x < b.width; ++x) {
            const Eigen::Vector3d p = synth::back_project(kK, x, y, b.depth[b.index(x, y)]);
            worst = std::max(worst, std::abs(p.z() - z(p.x())));
        }
    }
    EXPECT_LT(worst, 1e-5);
}

TEST(Sensor, AxialNoiseFollowsTheKinectModelTimesNoiseScale) {
    for (double noise_scale : {1.0, 2.5}) {
        for (double z : {1.0, 2.0, 3.0}) {
            synth::SensorOptions o = no_dropout();
            o.noise_scale = noise_scale;
            const Stats st = depth_error(SensedScene(frontal_plane(z), 11).depth(o), z);
            const double sigma = noise_scale * kinect_sigma(z);
            EXPECT_EQ(st.valid, 1.0) << "z " << z;
            // 19200 samples: the sample sd is within ~1% of sigma; mm rounding adds 0.29 mm rms.
            const double expected = std::sqrt(sigma * sigma + 1e-6 / 12.0);
            EXPECT_NEAR(st.sd, expected, 0.05 * expected) << "z " << z << " scale " << noise_scale;
            EXPECT_LT(std::abs(st.mean), 4.0 * expected / std::sqrt(19200.0) + 0.0003)
                << "z " << z;
        }
    }
}

TEST(Sensor, DepthIsWholeMillimetresAndNoiseFreeWhenScaleIsZero) {
    SensedScene plane(frontal_plane(1.2345), 1);
    synth::SensorOptions o = no_dropout();
    o.noise_scale = 0;
    for (float v : plane.depth(o).data) ASSERT_NEAR(v, 1.235f, 1e-6);
    o.noise_scale = 2.5;
    const gmf::DepthImage n = plane.depth(o);
    for (float v : n.data) ASSERT_NEAR(v * 1000.0, std::round(v * 1000.0), 1e-3);
}

TEST(Sensor, DropoutRatesAndWorkingRange) {
    {
        SensedScene plane(frontal_plane(2.0), 5);
        synth::SensorOptions o = no_dropout();
        o.pixel_dropout = 0.1;
        const double lost = 1.0 - depth_error(plane.depth(o), 2).valid;
        EXPECT_NEAR(lost, 0.1, 0.01);
        o.pixel_dropout = 0;
        o.hole_rate = 4;
        const double holes = 1.0 - depth_error(plane.depth(o), 2).valid;
        EXPECT_GT(holes, 0.001);
        EXPECT_LT(holes, 0.3);
    }
    for (double z : {0.3, 4.5}) {  // outside the default 0.4-4 m range
        EXPECT_EQ(depth_error(SensedScene(frontal_plane(z), 5).depth(no_dropout()), z).valid, 0)
            << z;
    }
}

TEST(Sensor, GrazingSurfacesAndDepthEdgesLoseReturns) {
    // A floor-like plane seen at a glancing angle: y = 0.3 below the camera, stretching away.
    const synth::Scene floor = quad_scene({-3, 0.3, 0.5}, {3, 0.3, 0.5}, {3, 0.3, 3.9},
                                          {-3, 0.3, 3.9});
    const synth::RenderBuffers bf = synth::rasterize(floor.mesh, kK, kI);
    gmf::Rng rng(9);
    const gmf::DepthImage df = synth::simulate_depth(floor, bf, kK, kI, no_dropout(), rng);
    int seen = 0, kept_far = 0, seen_far = 0;
    for (int y = 0; y < bf.height; ++y) {
        for (int x = 0; x < bf.width; ++x) {
            const float ideal = bf.depth[bf.index(x, y)];
            if (ideal <= 0 || ideal > 3.8) continue;
            ++seen;
            // |cos(incidence)| = 0.3 y / |ray|: below grazing_cos = 0.3 for every floor pixel,
            // and far pixels (cos ~ 0.1) should lose about two thirds of their returns.
            if (ideal > 2.5) {
                ++seen_far;
                kept_far += df.at(x, y) > 0;
            }
        }
    }
    ASSERT_GT(seen_far, 200);
    ASSERT_GT(seen, seen_far);
    EXPECT_LT(double(kept_far) / seen_far, 0.5);

    // A step: the left half at 1.5 m, the right half at 3 m; with edge_dropout 1 every pixel
    // beside the jump is lost, and only those.
    synth::Scene step = frontal_plane(3.0);
    step.mesh.add_quad({-5, -5, 1.5}, {0.001, -5, 1.5}, {0.001, 5, 1.5}, {-5, 5, 1.5}, 0);
    const synth::RenderBuffers bs = synth::rasterize(step.mesh, kK, kI);
    synth::SensorOptions o = no_dropout();
    o.edge_dropout = 1.0;
    const gmf::DepthImage ds = synth::simulate_depth(step, bs, kK, kI, o, rng);
    for (int y = 0; y < bs.height; ++y) {
        for (int x = 0; x + 1 < bs.width; ++x) {
            const bool jump = std::abs(bs.depth[bs.index(x, y)] - bs.depth[bs.index(x + 1, y)]) > 1;
            if (jump) {
                EXPECT_EQ(ds.at(x, y), 0.0f);
                EXPECT_EQ(ds.at(x + 1, y), 0.0f);
            } else if (x > 0 && x + 2 < bs.width &&
                       std::abs(bs.depth[bs.index(x - 1, y)] - bs.depth[bs.index(x + 2, y)]) < 1) {
                EXPECT_GT(ds.at(x, y), 0.0f) << x << "," << y;
            }
        }
    }
}

TEST(Sensor, InvalidOptionsNameTheField) {
    auto message = [](synth::SensorOptions o) {
        try {
            o.validate();
        } catch (const gmf::InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    synth::SensorOptions o;
    o.max_depth = 0.2;
    EXPECT_NE(message(o).find("SensorOptions.max_depth"), std::string::npos) << message(o);
    o = {};
    o.noise_scale = -1;
    EXPECT_NE(message(o).find("SensorOptions.noise_scale"), std::string::npos) << message(o);
    o = {};
    o.pixel_dropout = 1.0;
    EXPECT_NE(message(o).find("SensorOptions.pixel_dropout"), std::string::npos) << message(o);
    o = {};
    o.grazing_cos = 1.0;
    EXPECT_NE(message(o).find("SensorOptions.grazing_cos"), std::string::npos) << message(o);
    EXPECT_EQ(message(synth::SensorOptions{}), "no error");
}
