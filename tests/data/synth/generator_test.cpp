// SPDX-License-Identifier: MIT
// `gmf synth` end to end on a tiny dataset (3 scenes x 4 fragments, 128 x 96 images, ~0.4 s):
// determinism, the 3DMatch layout as FragmentDataset reads it, and ground truth recomputed from
// the written files.
#include "gmf/data/synth/generator.hpp"

#include <gtest/gtest.h>

#include "file_bytes.hpp"

#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/data/synth/scene.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/io/threedmatch.hpp"
#include "test_data.hpp"
#include "synth_options.hpp"

namespace fs = std::filesystem;
using gmf::data::SynthOptions;

using gmf::test::slurp;
using gmf::test::tree;

namespace {

SynthOptions tiny(std::uint64_t seed = 3) {
    return gmf::test::small_synth(3, 4, 2, 128, 96, seed, 1);
}

nlohmann::json dataset_json(const fs::path& root) {
    return nlohmann::json::parse(slurp(root / "dataset.json"));
}

// Fraction of `from` points (mapped by T) with a `to` point within r, by an independent k-d tree.
double covered(const gmf::PointCloud& from, const gmf::PointCloud& to, const Eigen::Matrix4d& T,
               double r) {
    const gmf::geometry::KDTree3 tree(to.points);
    std::size_t n = 0;
    for (const auto& p : from.points) {
        double d2 = 0;
        tree.nearest(gmf::apply(T, p), &d2);
        n += d2 <= r * r;
    }
    return double(n) / double(from.points.size());
}

// Distance from p to triangle abc (closest point by Voronoi regions, Ericson 2005, 5.1.5).
double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                               const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return ap.norm();
    const Eigen::Vector3d bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return bp.norm();
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
    const Eigen::Vector3d cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return cp.norm();
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
        return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
    const double denom = 1.0 / (va + vb + vc);
    return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

double mesh_distance(const gmf::data::synth::Mesh& mesh, const Eigen::Vector3d& p) {
    double best = 1e9;
    for (const auto& t : mesh.triangles) {
        best = std::min(best, point_triangle_distance(p, mesh.vertices[t[0]],
                                                      mesh.vertices[t[1]], mesh.vertices[t[2]]));
    }
    return best;
}

double quantile(std::vector<double> v, double q) {
    std::nth_element(v.begin(), v.begin() + std::size_t(q * (v.size() - 1)), v.end());
    return v[std::size_t(q * (v.size() - 1))];
}

struct Split {
    std::string split, scene;
};

std::vector<Split> scenes_of(const fs::path& root) {
    const nlohmann::json j = dataset_json(root);
    std::vector<Split> out;
    for (const auto& s : j["scenes"]) out.push_back({s["split"], s["name"]});
    return out;
}

class TinyDataset : public ::testing::Test {
   protected:
    void SetUp() override {
        base_ = gmf::test::scratch_dir();  // once: each call empties the test's folder
        root_ = base_ / "synth";
        summary_ = gmf::data::generate_synthetic_dataset(root_, tiny(), false);
    }
    fs::path frag(const Split& s) const { return root_ / s.split / "fragments" / s.scene; }
    fs::path bench(const Split& s, const std::string& b) const {
        return root_ / s.split / "benchmarks" / b / s.scene;
    }
    fs::path base_, root_;
    gmf::data::SynthSummary summary_;
};

}  // namespace

TEST_F(TinyDataset, SameSeedSameBytesWhateverTheThreadsDifferentSeedDifferentData) {
    const fs::path again = base_ / "again";
    SynthOptions o = tiny();
    o.threads = 2;
    gmf::data::generate_synthetic_dataset(again, o, false);
    const auto a = tree(root_), b = tree(again);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_GT(a.size(), 3u * 4u * 4u);
    for (const auto& [name, bytes] : a) {
        ASSERT_TRUE(b.count(name)) << name;
        EXPECT_TRUE(bytes == b.at(name)) << name << " differs between two runs with one seed";
    }
    const fs::path other = base_ / "other";
    gmf::data::generate_synthetic_dataset(other, tiny(4), false);
    const auto c = tree(other);
    int differ = 0, same = 0;
    for (const auto& [name, bytes] : a) {
        if (name.find("cloud_bin_") == std::string::npos || !c.count(name)) continue;
        (bytes == c.at(name) ? same : differ) += 1;
    }
    EXPECT_EQ(same, 0);
    EXPECT_EQ(differ, 3 * 4 * 4);
}

TEST_F(TinyDataset, SplitsAndCountsMatchDatasetJsonAndFragmentDatasetReadsEveryPair) {
    const auto j = dataset_json(root_);
    EXPECT_EQ(j["format"], "gmf-synth");
    EXPECT_EQ(j["seed"], 3);
    std::set<std::string> splits;
    int m = 0, lo = 0;
    for (const auto& s : scenes_of(root_)) splits.insert(s.split);
    EXPECT_EQ(splits, (std::set<std::string>{"train", "val", "test"}));  // 3 scenes: one each
    for (const std::string split : {"train", "val", "test"}) {
        const fs::path layout = gmf::data::resolve_split(root_, split);
        EXPECT_EQ(layout, root_ / split);
        for (const std::string b : {"3DMatch", "3DLoMatch"}) {
            gmf::data::FragmentDatasetOptions o;
            o.benchmark = b;
            const gmf::data::FragmentDataset ds(layout, o);
            for (const auto& p : ds.pairs()) {
                EXPECT_TRUE(fs::exists(p.src_cloud) && fs::exists(p.tgt_cloud)) << p.src_cloud;
                EXPECT_TRUE(fs::exists(p.src_image) && fs::exists(p.tgt_image)) << p.src_image;
                if (b == "3DMatch") EXPECT_GT(p.overlap, 0.3);
                if (b == "3DLoMatch") EXPECT_TRUE(p.overlap > 0.1 && p.overlap <= 0.3);
            }
            (b == "3DMatch" ? m : lo) += int(ds.pairs().size());
        }
    }
    EXPECT_EQ(m, summary_.pairs_3dmatch);
    EXPECT_EQ(lo, summary_.pairs_3dlomatch);
    EXPECT_EQ(j["counts"]["pairs_3dmatch"], m);
    EXPECT_EQ(j["counts"]["pairs_3dlomatch"], lo);
    EXPECT_EQ(j["counts"]["fragments"], 12);
    EXPECT_GE(m, 3);  // consecutive fragments overlap by ~50%
    EXPECT_GE(lo, 1);
}

TEST_F(TinyDataset, FragmentFilesAgreeWithEachOther) {
    int close_views = 0;
    for (const Split& s : scenes_of(root_)) {
        const gmf::PinholeIntrinsics k = gmf::io::read_intrinsics(frag(s) / "camera-intrinsics.txt",
                                                                  128, 96);
        EXPECT_NEAR(k.fx, 585.0 * 128 / 640, 1e-9);
        for (int f = 0; f < 4; ++f) {
            const std::string stem = "cloud_bin_" + std::to_string(f);
            const gmf::PointCloud cloud = gmf::io::read_point_cloud(frag(s) / (stem + ".ply"));
            ASSERT_GT(cloud.size(), 2000u) << stem;
            ASSERT_EQ(cloud.colors.size(), cloud.size());
            // Fused into the reference camera and cropped to its 3 m volume.
            for (const auto& p : cloud.points) {
                ASSERT_LE(std::abs(p.x()), 1.5 + 1e-6);
                ASSERT_LE(std::abs(p.y()), 1.5 + 1e-6);
                ASSERT_GT(p.z(), 0.3);
            }
            const gmf::ColorImage c = gmf::io::read_color_image(frag(s) / (stem + ".color.png"));
            const gmf::DepthImage d = gmf::io::read_depth_png(frag(s) / (stem + ".depth.png"));
            ASSERT_EQ(c.width, 128);
            ASSERT_EQ(d.height, 96);
            ASSERT_EQ(c.height, 96);
            ASSERT_EQ(d.width, 128);
            // The reference depth image back-projects onto the fused cloud (same camera frame).
            gmf::PointCloud seen;
            int valid = 0;
            for (int y = 0; y < d.height; y += 2) {
                for (int x = 0; x < d.width; x += 2) {
                    const float z = d.at(x, y);
                    // Near enough that the raw pixel's noise (sigma < 1.5 cm) stays under the
                    // tolerance; the fused cloud holds 2 cm voxel means of two frames.
                    if (z <= 0 || z > 1.8) continue;
                    ++valid;
                    seen.points.emplace_back((x - k.cx) * z / k.fx, (y - k.cy) * z / k.fy, z);
                }
            }
            if (valid < 100) continue;  // a view of distant walls only
            EXPECT_GT(covered(seen, cloud, Eigen::Matrix4d::Identity(), 0.04), 0.9) << stem;
            Eigen::Matrix4d farther = Eigen::Matrix4d::Identity();
            farther(2, 3) = 0.15;
            EXPECT_LT(covered(seen, cloud, farther, 0.04), 0.6) << stem;
            ++close_views;
        }
    }
    EXPECT_GE(close_views, 4);
}

TEST_F(TinyDataset, FragmentsPosedByTheirPoseFileLieOnTheSceneMesh) {
    // Scene k is drawn from Rng(seed).fork(k).fork(0) (generator.cpp): rebuild its mesh.
    const auto splits = scenes_of(root_);
    for (std::size_t k = 0; k < splits.size(); ++k) {
        gmf::Rng rng = gmf::Rng(tiny().seed).fork(k).fork(0);
        const gmf::data::synth::Scene scene = gmf::data::synth::generate_scene(tiny().scene, rng);
        for (int f = 0; f < 4; ++f) {
            const std::string stem = "cloud_bin_" + std::to_string(f);
            const gmf::PointCloud cloud =
                gmf::io::read_point_cloud(frag(splits[k]) / (stem + ".ply"));
            const Eigen::Matrix4d pose = gmf::io::read_pose(frag(splits[k]) / (stem + ".pose.txt"));
            // A pose 10 cm off along the world diagonal moves every axis-aligned surface off.
            Eigen::Matrix4d off = pose;
            off.block<3, 1>(0, 3) += Eigen::Vector3d::Constant(0.1 / std::sqrt(3.0));
            std::vector<double> d, d_off;
            int within = 0;
            for (std::size_t i = 0; i < cloud.size(); i += cloud.size() / 150) {
                const Eigen::Vector3d& p = cloud.points[i];
                d.push_back(mesh_distance(scene.mesh, gmf::apply(pose, p)));
                d_off.push_back(mesh_distance(scene.mesh, gmf::apply(off, p)));
                // The depth noise (2.5 x the Kinect sigma at this depth, before averaging) plus
                // half a voxel bounds the residual of a fused point.
                const double sigma = 2.5 * (0.0012 + 0.0019 * (p.z() - 0.4) * (p.z() - 0.4));
                within += d.back() < 2.0 * sigma + 0.01;
            }
            EXPECT_LT(quantile(d, 0.5), 0.012) << splits[k].scene << " " << stem;
            EXPECT_GT(within, 0.95 * d.size()) << splits[k].scene << " " << stem;
            EXPECT_GT(quantile(d_off, 0.5), 0.025) << splits[k].scene << " " << stem;
        }
    }
}

TEST_F(TinyDataset, GroundTruthAlignsPairsAndReproducesTheOverlap) {
    int checked = 0;
    for (const Split& s : scenes_of(root_)) {
        std::vector<gmf::PointCloud> clouds;
        std::vector<Eigen::Matrix4d> poses;
        for (int f = 0; f < 4; ++f) {
            const std::string stem = "cloud_bin_" + std::to_string(f);
            clouds.push_back(gmf::io::read_point_cloud(frag(s) / (stem + ".ply")));
            poses.push_back(gmf::io::read_pose(frag(s) / (stem + ".pose.txt")));
        }
        std::map<std::pair<int, int>, double> overlap;
        for (const auto& e : gmf::io::read_gt_overlap(bench(s, "3DMatch") / "gt_overlap.log"))
            overlap[{e.i, e.j}] = e.overlap;
        ASSERT_EQ(overlap.size(), 6u);  // every pair of 4 fragments
        EXPECT_EQ(slurp(bench(s, "3DMatch") / "gt_overlap.log"),
                  slurp(bench(s, "3DLoMatch") / "gt_overlap.log"));
        std::set<std::pair<int, int>> listed;
        for (const std::string b : {"3DMatch", "3DLoMatch"}) {
            for (const auto& e : gmf::io::read_gt_log(bench(s, b) / "gt.log")) {
                ASSERT_EQ(e.n, 4);
                listed.insert({e.i, e.j});
                const double ov = overlap.at({e.i, e.j});
                EXPECT_TRUE(b == "3DMatch" ? ov > 0.3 : ov > 0.1 && ov <= 0.3) << b << " " << ov;
                // gt.log is the relative pose of the fragments' reference cameras.
                EXPECT_TRUE(e.T.isApprox(gmf::inverse_rigid(poses[e.i]) * poses[e.j], 1e-9));
                // Recomputed from the files: the same overlap, min over both directions.
                const double rj = covered(clouds[e.j], clouds[e.i], e.T, 0.03);
                const double ri = covered(clouds[e.i], clouds[e.j], gmf::inverse_rigid(e.T), 0.03);
                EXPECT_NEAR(std::min(ri, rj), ov, 2e-6) << s.scene << " " << e.i << "," << e.j;
                // Aligned means close: the overlapping points of j lie about a point spacing
                // (2 cm voxels of two independent samplings) from i's.
                auto median_gap = [&](const Eigen::Matrix4d& T) {
                    const gmf::geometry::KDTree3 tree(clouds[e.i].points);
                    std::vector<double> d;
                    for (const auto& p : clouds[e.j].points) {
                        double d2 = 0;
                        tree.nearest(gmf::apply(T, p), &d2);
                        if (d2 < 0.1 * 0.1) d.push_back(std::sqrt(d2));
                    }
                    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
                    return d[d.size() / 2];
                };
                EXPECT_LT(median_gap(e.T), 0.025) << s.scene << " " << e.i << "," << e.j;
                ++checked;
            }
        }
        for (const auto& [ij, ov] : overlap) EXPECT_EQ(listed.count(ij) == 1, ov > 0.1) << ov;
    }
    EXPECT_GE(checked, 4);
}

TEST_F(TinyDataset, RepeatedPairsHaveAnAliasThatRegistersAnotherCopy) {
    int repeated = 0, aliased = 0;
    for (const Split& s : scenes_of(root_)) {
        std::vector<gmf::PointCloud> clouds;
        for (int f = 0; f < 4; ++f) {
            clouds.push_back(gmf::io::read_point_cloud(
                frag(s) / ("cloud_bin_" + std::to_string(f) + ".ply")));
        }
        for (const std::string b : {"3DMatch", "3DLoMatch"}) {
            std::map<std::pair<int, int>, Eigen::Matrix4d> gt, alias;
            for (const auto& e : gmf::io::read_gt_log(bench(s, b) / "gt.log")) gt[{e.i, e.j}] = e.T;
            for (const auto& e : gmf::io::read_gt_log(bench(s, b) / "alias.log"))
                alias[{e.i, e.j}] = e.T;
            std::ifstream csv(bench(s, b) / "pairs.csv");
            std::string line;
            std::getline(csv, line);
            EXPECT_EQ(line, "i,j,overlap,repeated,alias");
            while (std::getline(csv, line)) {
                int i, j, rep;
                double ov, ratio;
                char c;
                std::istringstream ss(line);
                ASSERT_TRUE(ss >> i >> c >> j >> c >> ov >> c >> rep >> c >> ratio) << line;
                EXPECT_EQ(rep == 1, ratio >= SynthOptions{}.repeated_alias_min) << line;
                EXPECT_EQ(alias.count({i, j}) == 1, ratio > 0) << line;
                repeated += rep;
                if (ratio <= 0) continue;
                ++aliased;
                // The alias is a different transform (another copy, >= 30 cm away) that still
                // registers a real share of fragment j onto fragment i.
                const Eigen::Matrix4d& A = alias.at({i, j});
                const Eigen::Matrix4d& T = gt.at({i, j});
                const Eigen::Vector3d c0 = clouds[j].points[clouds[j].size() / 2];
                EXPECT_GT((gmf::apply(A, c0) - gmf::apply(T, c0)).norm(), 0.3) << line;
                const double under_alias = covered(clouds[j], clouds[i], A, 0.03);
                EXPECT_GT(under_alias, 0.05) << line;
                if (rep) EXPECT_GT(under_alias, 0.2 * covered(clouds[j], clouds[i], T, 0.03));
            }
        }
    }
    EXPECT_GE(repeated, 1) << "the tiny dataset (seed 3) should hold a repeated-structure pair";
    EXPECT_EQ(repeated, summary_.repeated_pairs);
    EXPECT_EQ(dataset_json(root_)["counts"]["repeated_pairs"], repeated);
    EXPECT_GE(aliased, repeated);
}

TEST(SynthOptions, InvalidOptionsNameTheFieldAndWriteNothing) {
    struct Case {
        std::string field;
        std::function<void(SynthOptions&)> set;
    };
    const std::vector<Case> cases = {
        {"SynthOptions.scenes", [](SynthOptions& o) { o.scenes = 0; }},
        {"SynthOptions.fragments_per_scene", [](SynthOptions& o) { o.fragments_per_scene = 1; }},
        {"SynthOptions.frames_per_fragment", [](SynthOptions& o) { o.frames_per_fragment = 0; }},
        {"SynthOptions.width", [](SynthOptions& o) { o.width = 8; }},
        {"SynthOptions.height", [](SynthOptions& o) { o.height = 5000; }},
        {"SynthOptions.voxel_size", [](SynthOptions& o) { o.voxel_size = 0; }},
        {"SynthOptions.train_fraction", [](SynthOptions& o) { o.train_fraction = 1.5; }},
        {"SynthOptions.train_fraction + val_fraction",
         [](SynthOptions& o) { o.train_fraction = o.val_fraction = 0.6; }},
        {"SynthOptions.fragment_step_deg", [](SynthOptions& o) { o.fragment_step_deg = 0; }},
        {"SynthOptions.frame_step_deg", [](SynthOptions& o) { o.frame_step_deg = -1; }},
        {"SynthOptions.fragment_extent", [](SynthOptions& o) { o.fragment_extent = 0.1; }},
        {"SynthOptions.pose_jitter_m", [](SynthOptions& o) { o.pose_jitter_m = 1; }},
        {"SynthOptions.overlap_radius", [](SynthOptions& o) { o.overlap_radius = 0; }},
        {"SynthOptions.repeated_min_area", [](SynthOptions& o) { o.repeated_min_area = 0; }},
        {"SynthOptions.repeated_alias_min", [](SynthOptions& o) { o.repeated_alias_min = -1; }},
        {"SynthOptions.threads", [](SynthOptions& o) { o.threads = -2; }},
        {"SceneOptions.clutter", [](SynthOptions& o) { o.scene.clutter = 0; }},
        {"SensorOptions.min_depth", [](SynthOptions& o) { o.sensor.min_depth = 0; }},
        {"SensorOptions.hole_rate", [](SynthOptions& o) { o.sensor.hole_rate = -1; }},
    };
    const fs::path out = gmf::test::scratch_dir() / "never";
    for (const Case& c : cases) {
        SynthOptions o = tiny();
        c.set(o);
        try {
            gmf::data::generate_synthetic_dataset(out, o, false);
            ADD_FAILURE() << c.field << ": no error";
        } catch (const gmf::InvalidArgument& e) {
            EXPECT_EQ(std::string(e.what()).rfind(c.field + " = ", 0), 0u)
                << "expected the message to start with " << c.field << ": " << e.what();
        }
    }
    EXPECT_FALSE(fs::exists(out));
    EXPECT_NO_THROW(tiny().validate());
}
