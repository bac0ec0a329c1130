// SPDX-License-Identifier: MIT
// The procedural rooms: deterministic in the seed, and their repeated instances are what the
// dataset claims: the same geometry (identical depth through the same relative camera) painted
// differently (different colour).
#include "gmf/data/synth/scene.hpp"

#include <gtest/gtest.h>

#include <map>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/fragment.hpp"
#include "gmf/data/synth/raster.hpp"
#include "gmf/data/synth/texture.hpp"

namespace synth = gmf::data::synth;

namespace {

synth::Scene scene_for(std::uint64_t seed, const synth::SceneOptions& o = {}) {
    gmf::Rng rng(seed);
    return synth::generate_scene(o, rng);
}

// A camera 1.6 m in front of the instance (its local +y side, the front of wall furniture),
// looking back at it: camera x = -local x, y = -local z (down), z = -local y (forward).
Eigen::Matrix4d camera_facing(const synth::RepeatedInstance& inst) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.block<3, 3>(0, 0) << -1, 0, 0, 0, 0, -1, 0, -1, 0;
    T.block<3, 1>(0, 3) = Eigen::Vector3d(0, inst.half.y() + 1.6, 0.2);
    return inst.pose.matrix() * T;
}

// The pixels through which the camera sees a point inside `inst` (its box shrunk by 1 mm).
std::vector<char> sees_instance(const synth::RenderBuffers& b, const gmf::PinholeIntrinsics& k,
                                const Eigen::Matrix4d& T_world_cam,
                                const synth::RepeatedInstance& inst) {
    std::vector<char> in(b.depth.size(), 0);
    for (int y = 0; y < b.height; ++y) {
        for (int x = 0; x < b.width; ++x) {
            const std::size_t i = b.index(x, y);
            if (b.surface[i] < 0) continue;
            const Eigen::Vector4d p = T_world_cam * synth::back_project(k, x, y, b.depth[i])
                                                        .homogeneous();
            in[i] = inst.contains(p.head<3>(), -0.001);
        }
    }
    return in;
}

// Per-pixel albedo (the paint, without the lighting, which differs between copies anyway).
std::vector<Eigen::Vector3f> albedo_image(const synth::Scene& s, const synth::RenderBuffers& b,
                                          const gmf::PinholeIntrinsics& k,
                                          const Eigen::Matrix4d& T_world_cam) {
    std::vector<Eigen::Vector3f> out(b.depth.size(), Eigen::Vector3f::Zero());
    for (int y = 0; y < b.height; ++y) {
        for (int x = 0; x < b.width; ++x) {
            const std::size_t i = b.index(x, y);
            if (b.surface[i] < 0) continue;
            const synth::Surface& f = s.mesh.surfaces[b.surface[i]];
            const Eigen::Vector3d p =
                (T_world_cam * synth::back_project(k, x, y, b.depth[i]).homogeneous()).head<3>();
            const Eigen::Vector3d d = p - f.origin;
            out[i] = synth::albedo(s.materials[f.material], d.dot(f.u_axis), d.dot(f.v_axis));
        }
    }
    return out;
}

}  // namespace

TEST(Scene, SameSeedSameSceneDifferentSeedDifferentScene) {
    const synth::Scene a = scene_for(4), b = scene_for(4), c = scene_for(5);
    ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
    for (std::size_t k = 0; k < a.mesh.vertices.size(); ++k)
        ASSERT_EQ(a.mesh.vertices[k], b.mesh.vertices[k]);
    ASSERT_EQ(a.materials.size(), b.materials.size());
    for (std::size_t k = 0; k < a.materials.size(); ++k)
        ASSERT_EQ(a.materials[k].seed, b.materials[k].seed);
    EXPECT_TRUE(a.mesh.vertices.size() != c.mesh.vertices.size() ||
                a.mesh.vertices[10] != c.mesh.vertices[10]);
    // A room: floor at 0, ceiling in 2.5-3.1 m, a polygon outline, a camera disc inside.
    EXPECT_GE(a.ceiling, 2.5);
    EXPECT_LE(a.ceiling, 3.1);
    EXPECT_GE(a.outline.size(), 4u);
    EXPECT_GT(a.mesh.triangle_count(), 500u);
}

TEST(Scene, RepeatedCopiesShareGeometryButNotColour) {
    const gmf::PinholeIntrinsics k = synth::scaled_kinect_intrinsics(160, 120);
    int compared = 0, differently_painted = 0, groups_seen = 0;
    for (std::uint64_t seed = 0; seed < 4; ++seed) {
        const synth::Scene s = scene_for(seed);
        std::map<int, std::vector<int>> groups;
        for (std::size_t i = 0; i < s.repeated.size(); ++i)
            groups[s.repeated[i].group].push_back(int(i));
        ASSERT_FALSE(groups.empty()) << "seed " << seed << ": no repeated furniture";
        for (const auto& [g, members] : groups) {
            ASSERT_GE(members.size(), 2u) << "seed " << seed << " group " << g;
            ++groups_seen;
            const synth::RepeatedInstance& a = s.repeated[members[0]];
            const Eigen::Matrix4d Ta = camera_facing(a);
            const synth::RenderBuffers ba = synth::rasterize(s.mesh, k, Ta);
            const std::vector<char> ina = sees_instance(ba, k, Ta, a);
            const std::vector<Eigen::Vector3f> ca = albedo_image(s, ba, k, Ta);
            for (std::size_t m = 1; m < members.size(); ++m) {
                const synth::RepeatedInstance& b = s.repeated[members[m]];
                ASSERT_TRUE(a.half.isApprox(b.half, 1e-12)) << "copies of one group differ in size";
                // The same relative camera for copy b: pose_b pose_a^-1 moves a onto b.
                const Eigen::Matrix4d Tb = camera_facing(b);
                const synth::RenderBuffers bb = synth::rasterize(s.mesh, k, Tb);
                const std::vector<char> inb = sees_instance(bb, k, Tb, b);
                const std::vector<Eigen::Vector3f> cb = albedo_image(s, bb, k, Tb);
                int both = 0, same_depth = 0;
                double colour_diff = 0;
                for (std::size_t i = 0; i < ina.size(); ++i) {
                    if (!ina[i] || !inb[i]) continue;
                    ++both;
                    same_depth += std::abs(ba.depth[i] - bb.depth[i]) < 1e-4;
                    colour_diff += (ca[i] - cb[i]).cwiseAbs().sum() / 3.0;
                }
                if (both < 300) continue;  // this view of a copy is blocked (a chair behind a table)
                ++compared;
                // Occluders in front of one copy only may break a few pixels, nothing more.
                EXPECT_GT(double(same_depth) / both, 0.97)
                    << "seed " << seed << " group " << g << " copies " << members[0] << ","
                    << members[m] << " half " << a.half.transpose() << " pixels " << both
                    << " centres " << a.pose.translation().transpose() << " / "
                    << b.pose.translation().transpose();
                colour_diff /= both;
                differently_painted += colour_diff > 0.04;
                EXPECT_GT(colour_diff, 0.005) << "seed " << seed << ": identically painted copies";
            }
        }
    }
    EXPECT_GE(groups_seen, 6);
    EXPECT_GE(compared, 10);
    EXPECT_GE(differently_painted, 0.9 * compared);
}

TEST(Scene, CameraDiscIsFreeOfFurniture) {
    // Every vertex at height below the camera path stays out of the camera's disc grown by
    // free_radius / 2 (footprints keep free_radius from the disc; the pose is at its centre).
    for (std::uint64_t seed = 0; seed < 4; ++seed) {
        const synth::Scene s = scene_for(seed);
        const double r = s.camera_radius + 0.5 * synth::SceneOptions{}.free_radius;
        for (std::size_t t = 0; t < s.mesh.triangles.size(); ++t) {
            const auto& tri = s.mesh.triangles[t];
            Eigen::Vector3d c = (s.mesh.vertices[tri[0]] + s.mesh.vertices[tri[1]] +
                                 s.mesh.vertices[tri[2]]) / 3.0;
            if (c.z() < 0.01 || c.z() > s.ceiling - 0.01) continue;  // floor and ceiling
            ASSERT_GT((c.head<2>() - s.centre).norm(), r) << "seed " << seed << " triangle " << t;
        }
    }
}

TEST(Scene, InvalidOptionsNameTheField) {
    auto message = [](synth::SceneOptions o) {
        try {
            o.validate();
        } catch (const gmf::InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    synth::SceneOptions o;
    o.clutter = 0;
    EXPECT_NE(message(o).find("SceneOptions.clutter"), std::string::npos) << message(o);
    o = {};
    o.repeated_max = 2;
    o.repeated_min = 3;
    EXPECT_NE(message(o).find("SceneOptions.repeated_min/max"), std::string::npos) << message(o);
    o = {};
    o.repeated_groups = 0;
    EXPECT_NE(message(o).find("SceneOptions.repeated_groups"), std::string::npos) << message(o);
    o = {};
    o.free_radius = -1;
    EXPECT_NE(message(o).find("SceneOptions.free_radius"), std::string::npos) << message(o);
    gmf::Rng rng(0);
    o = {};
    o.clutter = 9;
    EXPECT_THROW(synth::generate_scene(o, rng), gmf::InvalidArgument);
}
