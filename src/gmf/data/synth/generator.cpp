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
    int photo_materials = -1;     // -1: no photo library
    nlohmann::json variation;     // null unless randomised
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

nlohmann::json vec_json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json variation_json(const synth::SceneVariation& v) {
    return {{"clutter", v.clutter},
            {"noise_scale", v.noise_scale},
            {"hole_rate", v.hole_rate},
            {"fragment_step_deg", v.fragment_step_deg},
            {"repeated_groups", v.repeated_groups},
            {"repeated_min", v.repeated_min},
            {"repeated_max", v.repeated_max},
            {"light_offset", {v.light_offset.x(), v.light_offset.y()}},
            {"light_drop", v.light_drop},
            {"light_intensity", v.light_intensity},
            {"ambient", v.ambient},
            {"camera_height", v.camera_height}};
}

nlohmann::json lighting_json(const synth::Lighting& l) {
    return {{"position", vec_json(l.position)},
            {"colour", {l.colour.x(), l.colour.y(), l.colour.z()}},
            {"kelvin", l.kelvin},
            {"intensity", l.intensity},
            {"ambient", l.ambient},
            {"exposure", l.exposure}};
}

// The scene's light moved as `v` says: its offset is a share of the room's bounding box, kept
// 30 cm inside it, and it hangs light_drop below the ceiling.
Eigen::Vector3d placed_light(const synth::Scene& scene, const synth::SceneVariation& v) {
    Eigen::Vector2d lo = scene.outline.front(), hi = lo;
    for (const Eigen::Vector2d& p : scene.outline) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const Eigen::Vector2d ext = hi - lo, margin = Eigen::Vector2d::Constant(0.3);
    const Eigen::Vector2d xy = (scene.centre + v.light_offset.cwiseProduct(ext))
                                   .cwiseMax(lo + margin)
                                   .cwiseMin(hi - margin);
    return {xy.x(), xy.y(), scene.ceiling - v.light_drop};
}

SceneStats make_scene(const fs::path& out, const SynthOptions& options, int index,
                      const std::string& split, const synth::PhotoLibrary* photos,
                      const std::function<void()>& tick) {
    SceneStats stats;
    stats.name = scene_name(index);
    stats.split = split;
    Rng root = Rng(options.seed).fork(std::uint64_t(index));
    Rng scene_rng = root.fork(0), path_rng = root.fork(1), sensor_rng = root.fork(2);
    // Forks 3 and 4 feed only the variety options, so forks 0-2 give today's scenes unchanged.
    SynthOptions o = options;
    synth::SceneVariation variation;
    synth::CameraPathOptions path_options;
    if (o.randomize) {
        Rng vrng = root.fork(3);
        variation = synth::draw_scene_variation(o.randomization, vrng);
        o.scene.clutter = variation.clutter;
        o.sensor.noise_scale = variation.noise_scale;
        o.sensor.hole_rate = variation.hole_rate;
        o.fragment_step_deg = variation.fragment_step_deg;
        o.scene.repeated_groups_min = o.scene.repeated_groups = variation.repeated_groups;
        o.scene.repeated_min = variation.repeated_min;
        o.scene.repeated_max = variation.repeated_max;
        o.sensor.ambient = variation.ambient;
        path_options.height_min = path_options.height_max = variation.camera_height;
    }
    synth::Scene scene = synth::generate_scene(o.scene, scene_rng, photos);
    if (o.randomize) scene.light = placed_light(scene, variation);
    const synth::CameraPath path(scene, path_rng, path_options);
    synth::Lighting scene_light = synth::scene_lighting(scene, o.sensor.ambient);
    if (o.randomize) scene_light.intensity = variation.light_intensity;
    const bool vary_light = o.randomize || o.lighting_change.enabled;
    const bool record = vary_light || photos;
    nlohmann::json fragment_lights = nlohmann::json::array();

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
        if (vary_light) {
            Rng lrng = root.fork(4).fork(std::uint64_t(k));
            fo.lighting = synth::vary_lighting(scene_light, o.lighting_change, lrng);
            nlohmann::json light = lighting_json(*fo.lighting);
            light["fragment"] = k;
            fragment_lights.push_back(std::move(light));
        }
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
    if (record) {
        int photo_materials = 0;
        for (const synth::Material& m : scene.materials)
            photo_materials += m.pattern == synth::Pattern::kPhoto ? 1 : 0;
        if (photos) stats.photo_materials = photo_materials;
        nlohmann::json doc = {{"scene", stats.name},
                              {"materials", scene.materials.size()},
                              {"photo_materials", photo_materials},
                              {"light", lighting_json(scene_light)},
                              {"camera_height", path.height()},
                              {"path_centre", {scene.centre.x(), scene.centre.y()}},
                              {"ceiling", scene.ceiling}};
        if (o.randomize) {
            stats.variation = variation_json(variation);
            doc["variation"] = stats.variation;
        }
        if (vary_light) doc["fragment_lighting"] = fragment_lights;
        io::write_file_atomic(frag_dir / "synth_scene.json", doc.dump(2) + "\n");
    }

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

nlohmann::json range_json(const synth::Range& r) { return {r.lo, r.hi}; }
nlohmann::json range_json(const synth::IntRange& r) { return {r.lo, r.hi}; }

// The variety options, added to dataset.json's options only when on, so that a default
// dataset.json is unchanged.
void add_variety_json(const SynthOptions& o, const synth::PhotoLibrary* photos, nlohmann::json& j) {
    if (photos) {
        nlohmann::json files = nlohmann::json::array();
        for (std::size_t i = 0; i < photos->size(); ++i) {
            const synth::Photo& p = *(*photos)[i];
            files.push_back({{"file", p.source},
                             {"width", p.source_width},
                             {"height", p.source_height},
                             {"used_width", p.image.width},
                             {"used_height", p.image.height}});
        }
        nlohmann::json paths = nlohmann::json::array();
        for (const fs::path& p : o.photo_textures) paths.push_back(p.string());
        j["photo_textures"] = {{"paths", paths}, {"max_side", o.photo.max_side}, {"files", files}};
    }
    if (o.randomize) {
        const synth::RandomizeOptions& r = o.randomization;
        j["randomize"] = {{"clutter", range_json(r.clutter)},
                          {"noise_scale", range_json(r.noise_scale)},
                          {"hole_rate", range_json(r.hole_rate)},
                          {"fragment_step_deg", range_json(r.fragment_step_deg)},
                          {"repeated_groups", range_json(r.repeated_groups)},
                          {"repeated_min", range_json(r.repeated_min)},
                          {"repeated_extra", range_json(r.repeated_extra)},
                          {"light_offset", range_json(r.light_offset)},
                          {"light_drop", range_json(r.light_drop)},
                          {"light_intensity", range_json(r.light_intensity)},
                          {"ambient", range_json(r.ambient)},
                          {"camera_height", range_json(r.camera_height)}};
    }
    if (o.randomize || o.lighting_change.enabled) {
        const synth::LightingChangeOptions& l = o.lighting_change;
        j["lighting_change"] = {{"kelvin", {l.kelvin_min, l.kelvin_max}},
                                {"intensity_sigma", l.intensity_sigma},
                                {"shift_m", l.shift_m},
                                {"exposure_sigma", l.exposure_sigma}};
    }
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
    photo.validate();
    randomization.validate();
    lighting_change.validate();
}

SynthSummary generate_synthetic_dataset(const fs::path& out, const SynthOptions& options,
                                        bool progress) {
    options.validate();
    const auto start = std::chrono::steady_clock::now();
    // Decoded once, before any scene (and before anything is written, so that a bad photo path
    // leaves no output), and shared read-only by all scenes.
    std::shared_ptr<const synth::PhotoLibrary> photos;
    if (!options.photo_textures.empty())
        photos = synth::PhotoLibrary::load_cached(options.photo_textures, options.photo);
    try {
        fs::create_directories(out);
        io::remove_stale_temporaries(out, /*recursive=*/true);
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
            stats[k] = make_scene(out, options, k, splits[k], photos.get(), tick);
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
        nlohmann::json entry = {{"name", s.name},
                                {"split", s.split},
                                {"fragments", s.fragments},
                                {"pairs_3dmatch", s.pairs_3dmatch},
                                {"pairs_3dlomatch", s.pairs_3dlomatch},
                                {"repeated_pairs", s.repeated_pairs}};
        if (s.photo_materials >= 0) entry["photo_materials"] = s.photo_materials;
        if (!s.variation.is_null()) entry["variation"] = s.variation;
        scenes.push_back(std::move(entry));
        summary.scenes += 1;
        summary.fragments += s.fragments;
        summary.pairs_3dmatch += s.pairs_3dmatch;
        summary.pairs_3dlomatch += s.pairs_3dlomatch;
        summary.repeated_pairs += s.repeated_pairs;
    }
    const PinholeIntrinsics k = synth::scaled_kinect_intrinsics(options.width, options.height);
    nlohmann::json options_doc = options_json(options);
    add_variety_json(options, photos.get(), options_doc);
    const nlohmann::json doc = {
        {"format", "gmf-synth"},
        {"version", kFormatVersion},
        {"seed", options.seed},
        {"options", options_doc},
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
