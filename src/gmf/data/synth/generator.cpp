// SPDX-License-Identifier: MIT
#include "gmf/data/synth/generator.hpp"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/data/synth/fragment.hpp"
#include "gmf/data/synth/overlap.hpp"
#include "gmf/data/synth/trajectory.hpp"
#include "gmf/data/synth/neighbour_grid.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/ply.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/io/threedmatch.hpp"

namespace gmf::data {

namespace {

namespace fs = std::filesystem;
using synth::Fragment;

constexpr int kFormatVersion = 1;
constexpr double kMatchMin = 0.3;  // spec §6: 3DMatch > 30%, 3DLoMatch 10-30%
constexpr double kLoMatchMin = 0.1;
constexpr double kInstanceMargin = 0.03;  // m around a repeated instance's box
constexpr double kShellMargin = 0.05;     // m: closer to a wall, floor or ceiling is "shell"

struct SceneStats {
    std::string name, split;
    int fragments = 0, pairs_3dmatch = 0, pairs_3dlomatch = 0, repeated_pairs = 0;
};

std::string scene_name(int k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "synth-%04d", k);
    return buf;
}

// Scene k's split: train first, then val, then test (scenes are i.i.d., so contiguous blocks are
// as good as a shuffle and easier to read).
std::vector<std::string> assign_splits(const SynthOptions& o) {
    const int n = o.scenes;
    const double test_fraction = std::max(0.0, 1.0 - o.train_fraction - o.val_fraction);
    int n_val = int(std::lround(o.val_fraction * n)), n_test = int(std::lround(test_fraction * n));
    if (n >= 3) {
        if (o.val_fraction > 0) n_val = std::max(n_val, 1);
        if (test_fraction > 1e-9) n_test = std::max(n_test, 1);
    }
    n_val = std::min(n_val, n);
    n_test = std::min(n_test, n - n_val);
    int n_train = n - n_val - n_test;
    if (n >= 3 && o.train_fraction > 0 && n_train == 0) {
        n_train = 1;
        (n_test > n_val ? n_test : n_val) -= 1;
    }
    std::vector<std::string> split(n);
    for (int k = 0; k < n; ++k)
        split[k] = k < n_train ? "train" : k < n_train + n_val ? "val" : "test";
    return split;
}

std::string fmt(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6f", v);
    return buf;
}

struct PairRecord {
    int i, j;
    double overlap;
    double alias;  // AliasOverlap::ratio
    bool repeated;
    Eigen::Matrix4d T;
    synth::Matrix6d info;
    Eigen::Matrix4d T_alias;  // AliasOverlap::T_i_j, meaningful when alias > 0
};

void write_benchmark(const fs::path& dir, const std::vector<PairRecord>& pairs, int n,
                     const std::vector<io::OverlapEntry>& all_overlaps) {
    fs::create_directories(dir);
    std::vector<io::GtLogEntry> log, alias_log;
    std::vector<io::GtInfoEntry> info;
    std::ostringstream csv;
    csv << "i,j,overlap,repeated,alias\n";
    for (const PairRecord& p : pairs) {
        log.push_back({p.i, p.j, n, p.T});
        info.push_back({p.i, p.j, n, p.info});
        if (p.alias > 0) alias_log.push_back({p.i, p.j, n, p.T_alias});
        csv << p.i << ',' << p.j << ',' << fmt(p.overlap) << ',' << (p.repeated ? 1 : 0) << ','
            << fmt(p.alias) << '\n';
    }
    io::write_gt_log(dir / "gt.log", log);
    io::write_gt_log(dir / "alias.log", alias_log);
    io::write_gt_info(dir / "gt.info", info);
    io::write_gt_overlap(dir / "gt_overlap.log", all_overlaps);
    io::write_file_atomic(dir / "pairs.csv", csv.str());
}

SceneStats make_scene(const fs::path& out, const SynthOptions& o, int index,
                      const std::string& split, const std::function<void()>& tick) {
    SceneStats stats;
    stats.name = scene_name(index);
    stats.split = split;
    Rng root = Rng(o.seed).fork(std::uint64_t(index));
    Rng scene_rng = root.fork(0), path_rng = root.fork(1), sensor_rng = root.fork(2);
    const synth::Scene scene = synth::generate_scene(o.scene, scene_rng);
    const synth::CameraPath path(scene, path_rng);

    synth::FragmentOptions fo;
    fo.frames = o.frames_per_fragment;
    fo.frame_step = o.frame_step_deg * M_PI / 180.0;
    fo.intrinsics = synth::scaled_kinect_intrinsics(o.width, o.height);
    fo.sensor = o.sensor;
    fo.fusion.voxel_size = o.voxel_size;
    fo.fusion.extent = o.fragment_extent;
    fo.jitter_m = o.pose_jitter_m;
    fo.jitter_rad = o.pose_jitter_deg * M_PI / 180.0;

    const fs::path frag_dir = out / split / "fragments" / stats.name;
    fs::create_directories(frag_dir);
    io::write_intrinsics(frag_dir / "camera-intrinsics.txt", fo.intrinsics);
    const int n = o.fragments_per_scene;
    std::vector<Fragment> fragments;
    fragments.reserve(n);
    for (int k = 0; k < n; ++k) {
        Rng frng = sensor_rng.fork(std::uint64_t(k));
        const double s0 = k * o.fragment_step_deg * M_PI / 180.0;
        fragments.push_back(synth::make_fragment(scene, path, s0, fo, frng));
        const Fragment& f = fragments.back();
        const std::string stem = "cloud_bin_" + std::to_string(k);
        io::write_ply(frag_dir / (stem + ".ply"), f.cloud);
        io::write_png(frag_dir / (stem + ".color.png"), f.colour);
        io::write_depth_png(frag_dir / (stem + ".depth.png"), f.depth);
        io::write_pose(frag_dir / (stem + ".pose.txt"), f.pose);
        tick();
    }
    stats.fragments = n;

    // Pairs: every i < j; the fragment clouds are converted to float32 by the PLY writer, so the
    // ground truth is computed on the values a reader will see.
    std::vector<PointCloud> clouds(n);
    std::vector<std::unique_ptr<synth::NeighbourGrid>> grids(n);
    std::vector<std::vector<int>> counts(n);
    std::vector<std::vector<std::uint8_t>> masks(n);
    for (int k = 0; k < n; ++k) {
        clouds[k] = fragments[k].cloud;
        for (auto& p : clouds[k].points) p = rounded_to_float(p);
        grids[k] = std::make_unique<synth::NeighbourGrid>(clouds[k].points, o.overlap_radius);
        counts[k] =
            synth::instance_counts(scene.repeated, clouds[k], fragments[k].pose, kInstanceMargin);
        masks[k] = synth::furniture_mask(scene, clouds[k], fragments[k].pose, kShellMargin);
    }
    const int min_points = std::max(1, int(o.repeated_min_area / (o.voxel_size * o.voxel_size)));
    std::vector<PairRecord> match, lomatch;
    std::vector<io::OverlapEntry> overlaps;
    for (int i = 0; i < n; ++i) {
        for (int j = i + 1; j < n; ++j) {
            const Eigen::Matrix4d T = inverse_rigid(fragments[i].pose) * fragments[j].pose;
            const synth::PairOverlap ov =
                synth::compute_overlap(clouds[i], *grids[i], clouds[j], *grids[j], T);
            overlaps.push_back({i, j, std::round(ov.overlap * 1e6) / 1e6});
            if (ov.overlap <= kLoMatchMin) continue;
            std::vector<Eigen::Vector3d> pts;
            pts.reserve(ov.overlap_i.size());
            for (std::size_t k : ov.overlap_i) pts.push_back(clouds[i].points[k]);
            const synth::AliasOverlap alias =
                synth::alias_overlap(scene.repeated, clouds[j], masks[j], fragments[j].pose,
                                     counts[j], *grids[i], fragments[i].pose, counts[i], T,
                                     min_points);
            // The flag follows the value pairs.csv holds (6 decimals), so readers agree with it.
            const double alias_ratio = std::round(alias.ratio * 1e6) / 1e6;
            PairRecord rec{i,
                           j,
                           ov.overlap,
                           alias_ratio,
                           alias_ratio >= o.repeated_alias_min,
                           T,
                           synth::information_matrix(pts),
                           alias.T_i_j};
            (ov.overlap > kMatchMin ? match : lomatch).push_back(rec);
            stats.repeated_pairs += rec.repeated ? 1 : 0;
        }
    }
    stats.pairs_3dmatch = int(match.size());
    stats.pairs_3dlomatch = int(lomatch.size());
    write_benchmark(out / split / "benchmarks" / "3DMatch" / stats.name, match, n, overlaps);
    write_benchmark(out / split / "benchmarks" / "3DLoMatch" / stats.name, lomatch, n, overlaps);
    return stats;
}

nlohmann::json options_json(const SynthOptions& o) {
    const auto& s = o.scene;
    const auto& d = o.sensor;
    return {{"scenes", o.scenes},
            {"fragments_per_scene", o.fragments_per_scene},
            {"frames_per_fragment", o.frames_per_fragment},
            {"width", o.width},
            {"height", o.height},
            {"voxel_size", o.voxel_size},
            {"seed", o.seed},
            {"train_fraction", o.train_fraction},
            {"val_fraction", o.val_fraction},
            {"fragment_step_deg", o.fragment_step_deg},
            {"frame_step_deg", o.frame_step_deg},
            {"fragment_extent", o.fragment_extent},
            {"pose_jitter_m", o.pose_jitter_m},
            {"pose_jitter_deg", o.pose_jitter_deg},
            {"overlap_radius", o.overlap_radius},
            {"repeated_min_area", o.repeated_min_area},
            {"repeated_alias_min", o.repeated_alias_min},
            {"scene",
             {{"clutter", s.clutter},
              {"repeated_groups_min", s.repeated_groups_min},
              {"repeated_groups", s.repeated_groups},
              {"repeated_min", s.repeated_min},
              {"repeated_max", s.repeated_max},
              {"free_radius", s.free_radius}}},
            {"sensor",
             {{"min_depth", d.min_depth},
              {"max_depth", d.max_depth},
              {"noise_scale", d.noise_scale},
              {"disparity_step", d.disparity_step},
              {"grazing_cos", d.grazing_cos},
              {"edge_dropout", d.edge_dropout},
              {"hole_rate", d.hole_rate},
              {"pixel_dropout", d.pixel_dropout},
              {"colour_noise", d.colour_noise},
              {"ambient", d.ambient}}}};
}

}  // namespace

void SynthOptions::validate() const {
    auto fail = [](const std::string& field, const std::string& value, const char* rule) {
        throw InvalidArgument("SynthOptions." + field + " = " + value + ": " + rule);
    };
    auto str = [](double v) { return fmt(v); };
    if (scenes < 1 || scenes > 100000)
        fail("scenes", std::to_string(scenes), "must be in [1, 100000]");
    if (fragments_per_scene < 2 || fragments_per_scene > 1000)
        fail("fragments_per_scene", std::to_string(fragments_per_scene), "must be in [2, 1000]");
    if (frames_per_fragment < 1 || frames_per_fragment > 200)
        fail("frames_per_fragment", std::to_string(frames_per_fragment), "must be in [1, 200]");
    if (width < 16 || width > 4096) fail("width", std::to_string(width), "must be in [16, 4096]");
    if (height < 16 || height > 4096)
        fail("height", std::to_string(height), "must be in [16, 4096]");
    if (!(voxel_size >= 0.005 && voxel_size <= 0.2))
        fail("voxel_size", str(voxel_size), "must be in [0.005, 0.2] m");
    if (!(train_fraction >= 0 && train_fraction <= 1))
        fail("train_fraction", str(train_fraction), "must be in [0, 1]");
    if (!(val_fraction >= 0 && val_fraction <= 1))
        fail("val_fraction", str(val_fraction), "must be in [0, 1]");
    if (train_fraction + val_fraction > 1.0 + 1e-9)
        fail("train_fraction + val_fraction", str(train_fraction + val_fraction), "must be <= 1");
    if (!(fragment_step_deg > 0 && fragment_step_deg <= 180))
        fail("fragment_step_deg", str(fragment_step_deg), "must be in (0, 180]");
    if (!(frame_step_deg >= 0 && frame_step_deg <= 30))
        fail("frame_step_deg", str(frame_step_deg), "must be in [0, 30]");
    if (!(fragment_extent >= 0.5 && fragment_extent <= 10))
        fail("fragment_extent", str(fragment_extent), "must be in [0.5, 10] m");
    if (!(pose_jitter_m >= 0 && pose_jitter_m <= 0.1))
        fail("pose_jitter_m", str(pose_jitter_m), "must be in [0, 0.1] m");
    if (!(pose_jitter_deg >= 0 && pose_jitter_deg <= 5))
        fail("pose_jitter_deg", str(pose_jitter_deg), "must be in [0, 5] deg");
    if (!(overlap_radius > 0 && overlap_radius <= 0.5))
        fail("overlap_radius", str(overlap_radius), "must be in (0, 0.5] m");
    if (!(repeated_min_area > 0 && repeated_min_area <= 10))
        fail("repeated_min_area", str(repeated_min_area), "must be in (0, 10] m^2");
    if (!(repeated_alias_min > 0 && repeated_alias_min <= 10))
        fail("repeated_alias_min", str(repeated_alias_min), "must be in (0, 10]");
    if (threads < 0 || threads > 1024)
        fail("threads", std::to_string(threads), "must be in [0, 1024]");
    scene.validate();
    sensor.validate();
}

SynthSummary generate_synthetic_dataset(const fs::path& out, const SynthOptions& options,
                                        bool progress) {
    options.validate();
    const auto start = std::chrono::steady_clock::now();
    try {
        fs::create_directories(out);
    } catch (const fs::filesystem_error& e) {
        throw IoError(out.string() + ": cannot create the output directory: " + e.what());
    }
    const std::vector<std::string> splits = assign_splits(options);
    std::vector<SceneStats> stats(options.scenes);
    Progress bar("synth", std::size_t(options.scenes) * options.fragments_per_scene, progress);
    auto tick = [&bar] {
#pragma omp critical(gmf_synth_progress)
        bar.tick();
    };
    std::exception_ptr error;
    const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (int k = 0; k < options.scenes; ++k) {
        try {
            stats[k] = make_scene(out, options, k, splits[k], tick);
        } catch (...) {
#pragma omp critical(gmf_synth_error)
            if (!error) error = std::current_exception();
        }
    }
    bar.finish();
    if (error) std::rethrow_exception(error);

    SynthSummary summary;
    nlohmann::json split_lists = {{"train", nlohmann::json::array()},
                                  {"val", nlohmann::json::array()},
                                  {"test", nlohmann::json::array()}};
    nlohmann::json scenes = nlohmann::json::array();
    for (const SceneStats& s : stats) {
        split_lists[s.split].push_back(s.name);
        scenes.push_back({{"name", s.name},
                          {"split", s.split},
                          {"fragments", s.fragments},
                          {"pairs_3dmatch", s.pairs_3dmatch},
                          {"pairs_3dlomatch", s.pairs_3dlomatch},
                          {"repeated_pairs", s.repeated_pairs}});
        summary.scenes += 1;
        summary.fragments += s.fragments;
        summary.pairs_3dmatch += s.pairs_3dmatch;
        summary.pairs_3dlomatch += s.pairs_3dlomatch;
        summary.repeated_pairs += s.repeated_pairs;
    }
    const PinholeIntrinsics k = synth::scaled_kinect_intrinsics(options.width, options.height);
    const nlohmann::json doc = {
        {"format", "gmf-synth"},
        {"version", kFormatVersion},
        {"seed", options.seed},
        {"options", options_json(options)},
        {"intrinsics",
         {{"width", k.width},
          {"height", k.height},
          {"fx", k.fx},
          {"fy", k.fy},
          {"cx", k.cx},
          {"cy", k.cy}}},
        {"overlap",
         {{"definition",
           "min over both directions of the fraction of a fragment's points with a point of the "
           "other within radius after ground-truth alignment"},
          {"radius", options.overlap_radius},
          {"3dmatch_min", kMatchMin},
          {"3dlomatch_min", kLoMatchMin}}},
        {"gt_info",
         "sum of J^T J, J = [I3 | -2 [p]x] over <= 5000 overlapping points p of bin i (3DMatch "
         "toolbox convention, parameters (t, q_xyz))"},
        {"repeated",
         "pairs.csv column alias: the best wrong transform that maps one copy of a row of "
         "identical furniture onto another (copy a seen by bin j, copy b by bin i), scored by the "
         "number of bin-j furniture points (farther than 5 cm from walls, floor and ceiling) it "
         "registers within the overlap radius, divided by that number under the ground truth; "
         "repeated = alias >= repeated_alias_min"},
        {"splits", split_lists},
        {"scenes", scenes},
        {"counts",
         {{"scenes", summary.scenes},
          {"fragments", summary.fragments},
          {"pairs_3dmatch", summary.pairs_3dmatch},
          {"pairs_3dlomatch", summary.pairs_3dlomatch},
          {"repeated_pairs", summary.repeated_pairs}}}};
    io::write_file_atomic(out / "dataset.json", doc.dump(2) + "\n");
    summary.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
}

}  // namespace gmf::data
