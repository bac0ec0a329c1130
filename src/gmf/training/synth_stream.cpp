// SPDX-License-Identifier: MIT
#include "gmf/training/synth_stream.hpp"

#include <omp.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/geometry/fpfh_json.hpp"
#include "gmf/io/point_cloud_io.hpp"

namespace gmf::training {

namespace fs = std::filesystem;

void SynthStreamOptions::validate() const {
    const auto fail = [](const std::string& field, const std::string& value,
                         const std::string& why) {
        throw InvalidArgument("SynthStreamOptions." + field + " = " + value + ": " + why);
    };
    if (pool_scenes < 1) fail("pool_scenes", std::to_string(pool_scenes), "must be >= 1");
    if (steps_per_scene < 1) {
        fail("steps_per_scene", std::to_string(steps_per_scene), "must be >= 1");
    }
    if (lookahead < 0) fail("lookahead", std::to_string(lookahead), "must be >= 0");
    if (threads < 1) fail("threads", std::to_string(threads), "must be >= 1");
    if (benchmark != "3DMatch" && benchmark != "3DLoMatch" && benchmark != "all") {
        fail("benchmark", "'" + benchmark + "'", "must be 3DMatch, 3DLoMatch or all");
    }
    if (!prepare.descriptor_dir.empty()) {
        fail("prepare.descriptor_dir", prepare.descriptor_dir.string(),
             "a stream's scenes have no descriptor caches (FPFH is computed)");
    }
    data::SynthOptions one = synth;
    one.scenes = 1;
    one.train_fraction = 1.0;
    one.val_fraction = 0.0;
    one.validate();
    prepare.validate();
}

nlohmann::json SynthStreamOptions::to_json() const {
    // The generator's options as `gmf synth` records them, less what the stream sets per scene.
    nlohmann::json s = {{"fragments", synth.fragments_per_scene},
                        {"frames", synth.frames_per_fragment},
                        {"width", synth.width},
                        {"height", synth.height},
                        {"voxel", synth.voxel_size},
                        {"fragment_step_deg", synth.fragment_step_deg},
                        {"frame_step_deg", synth.frame_step_deg},
                        {"extent", synth.fragment_extent},
                        {"clutter", synth.scene.clutter},
                        {"repeated_groups", synth.scene.repeated_groups},
                        {"repeated_groups_min", synth.scene.repeated_groups_min},
                        {"depth_noise", synth.sensor.noise_scale},
                        {"hole_rate", synth.sensor.hole_rate}};
    // The variety options, only when on (a run without them logs as before they existed).
    if (synth.randomize) s["randomize"] = true;
    if (synth.lighting_change.enabled) s["lighting_change"] = true;
    if (!synth.photo_textures.empty()) {
        nlohmann::json photos = nlohmann::json::array();
        for (const auto& p : synth.photo_textures) photos.push_back(p.string());
        s["photo_textures"] = photos;
        s["photo_max_side"] = synth.photo.max_side;
    }
    return {{"seed", seed},
            {"pool_scenes", pool_scenes},
            {"steps_per_scene", steps_per_scene},
            {"benchmark", benchmark},
            {"synth", s},
            {"fpfh", geometry::fpfh_options_json(prepare.fpfh)},
            {"mutual", prepare.match.mutual},
            {"min_correspondences", prepare.min_correspondences}};
}

std::uint64_t SynthStream::scene_seed(std::uint64_t seed, std::int64_t k) {
    return Rng(seed ^ 0x73796e7468ULL).fork(static_cast<std::uint64_t>(k)).next_u64();
}

SynthStream::SynthStream(SynthStreamOptions options, std::int64_t first_step)
    : options_(std::move(options)) {
    options_.validate();
    if (first_step < 0) throw InvalidArgument("SynthStream: first_step must be >= 0");
    if (options_.work_dir.empty()) {
        work_ = fs::temp_directory_path() /
                ("gmf-stream-" + std::to_string(::getpid()) + "-" +
                 std::to_string(reinterpret_cast<std::uintptr_t>(this) & 0xffffff));
        own_work_ = true;
    } else {
        work_ = options_.work_dir;
    }
    try {
        fs::create_directories(work_);
    } catch (const fs::filesystem_error& e) {
        throw IoError(work_.string() + ": cannot create the stream's scratch folder: " + e.what());
    }
    next_ = first_step / options_.steps_per_scene;
    need_until_ = next_ + options_.pool_scenes;
    producer_ = std::thread([this] { produce(); });
}

SynthStream::~SynthStream() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    cv_.notify_all();
    if (producer_.joinable()) producer_.join();
    std::error_code ec;
    if (own_work_) {
        fs::remove_all(work_, ec);
    } else {
        for (const auto& [k, pairs] : scenes_) {
            fs::remove_all(work_ / ("scene-" + std::to_string(k)), ec);
        }
    }
}

std::vector<PairSample> SynthStream::make_scene(std::int64_t k) {
    const std::string name = "stream-" + std::to_string(k);
    const fs::path dir = work_ / ("scene-" + std::to_string(k));
    data::SynthOptions o = options_.synth;
    o.scenes = 1;
    o.seed = scene_seed(options_.seed, k);
    o.train_fraction = 1.0;
    o.val_fraction = 0.0;
    o.threads = 1;
    fs::remove_all(dir);  // a leftover of an interrupted run with the same work_dir
    data::generate_synthetic_dataset(dir, o, /*progress=*/false);
    const fs::path root = data::resolve_split(dir, "train");

    std::vector<std::string> benches;
    if (options_.benchmark == "all") {
        benches = {"3DMatch", "3DLoMatch"};
    } else {
        benches = {options_.benchmark};
    }
    // FPFH once per fragment for both benchmarks (the recipe of pair_cache.hpp's prepare_pairs).
    std::map<fs::path, geometry::Keypoints> keypoints;
    const auto fragment = [&](const fs::path& path) -> const geometry::Keypoints& {
        auto it = keypoints.find(path);
        if (it == keypoints.end()) {
            it = keypoints
                     .emplace(path, geometry::fpfh_keypoints(io::read_point_cloud(path),
                                                             options_.prepare.fpfh))
                     .first;
        }
        return it->second;
    };
    std::vector<PairSample> out;
    for (const auto& b : benches) {
        data::FragmentDatasetOptions fo;
        fo.benchmark = b;
        const data::FragmentDataset ds(root, fo);
        for (const data::FragmentPair& p : ds.pairs()) {
            PairSample s = pair_sample_without_correspondences(p);
            s.scene = name;
            s.correspondences = correspondence::match_descriptors(
                fragment(p.src_cloud), fragment(p.tgt_cloud), options_.prepare.match);
            if (s.correspondences.size() < options_.prepare.min_correspondences) continue;
            out.push_back(std::move(s));
        }
    }
    // Only the views stay on disk while the scene is in the pool (GMF reads them lazily).
    for (const auto& [path, kp] : keypoints) {
        std::error_code ec;
        fs::remove(path, ec);
        fs::remove(path.parent_path() / (path.stem().string() + ".depth.png"), ec);
    }
    return out;
}

void SynthStream::produce() {
    omp_set_num_threads(options_.threads);
    for (;;) {
        std::int64_t k = 0;
        {
            std::unique_lock<std::mutex> lock(mutex_);
            cv_.wait(lock, [&] { return stop_ || next_ < need_until_ + options_.lookahead; });
            if (stop_) return;
            k = next_++;
        }
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<PairSample> pairs;
        try {
            pairs = make_scene(k);
        } catch (...) {
            std::lock_guard<std::mutex> lock(mutex_);
            error_ = std::current_exception();
            cv_.notify_all();
            return;
        }
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.scenes += 1;
        stats_.pairs += pairs.size();
        stats_.make_seconds += s;
        scenes_.emplace(k, std::move(pairs));
        cv_.notify_all();
    }
}

void SynthStream::drop_before(std::int64_t first) {
    // Called with mutex_ held.
    while (!scenes_.empty() && scenes_.begin()->first < first) {
        const std::int64_t k = scenes_.begin()->first;
        if (on_drop) {
            for (const PairSample& p : scenes_.begin()->second) {
                on_drop(p.src_image);
                on_drop(p.tgt_image);
            }
        }
        scenes_.erase(scenes_.begin());
        std::error_code ec;
        fs::remove_all(work_ / ("scene-" + std::to_string(k)), ec);
    }
}

std::vector<const PairSample*> SynthStream::pool(std::int64_t step) {
    const std::int64_t first = step / options_.steps_per_scene;
    const std::int64_t end = first + options_.pool_scenes;
    const auto t0 = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(mutex_);
    if (!scenes_.empty() && first < scenes_.begin()->first) {
        throw InvalidArgument("SynthStream::pool: step " + std::to_string(step) +
                              " comes before a step already served (steps must not go back)");
    }
    if (end > need_until_) {
        need_until_ = end;
        cv_.notify_all();
    }
    const auto ready = [&] {
        if (error_) return true;
        for (std::int64_t k = first; k < end; ++k) {
            if (!scenes_.count(k)) return false;
        }
        return true;
    };
    cv_.wait(lock, ready);
    if (error_) std::rethrow_exception(error_);
    stats_.wait_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    drop_before(first);
    std::vector<const PairSample*> out;
    for (std::int64_t k = first; k < end; ++k) {
        for (const PairSample& p : scenes_.at(k)) out.push_back(&p);
    }
    if (out.empty()) {
        throw InvalidArgument("SynthStream: scenes " + std::to_string(first) + "–" +
                              std::to_string(end - 1) + " have no pair with at least " +
                              std::to_string(options_.prepare.min_correspondences) +
                              " correspondences (raise pool_scenes)");
    }
    return out;
}

SynthStreamStats SynthStream::stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
}

}  // namespace gmf::training
