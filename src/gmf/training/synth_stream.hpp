// SPDX-License-Identifier: MIT
// Training pairs from synthetic scenes made while training runs (issue 16 item 3): no fixed
// corpus to build, store or rebuild on a fresh machine, and no pair seen in more than a few
// hundred steps. Scene k comes from `gmf synth`'s generator with a seed drawn from (seed, k);
// its pairs are matched with the recipe of `gmf evaluate` (pair_cache.hpp, no cache) and kept
// while the scene is in the pool:
//
//   step t samples from the pairs of scenes [t / steps_per_scene, t / steps_per_scene + pool)
//
// so a new scene enters (and the oldest leaves) every steps_per_scene steps, and what step t
// sees depends on t alone: a run resumed at step t regenerates the same pool and continues as if
// it had not stopped. A producer thread makes scenes ahead of need on its own cores; pool()
// waits for them.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "gmf/data/synth/generator.hpp"
#include "gmf/training/pair_cache.hpp"

namespace gmf::training {

struct SynthStreamOptions {
    // Each scene's generator options; scenes, seed and the split fractions are set per scene.
    data::SynthOptions synth;
    std::uint64_t seed = 0;     // scene k's generator seed is Rng(seed).fork(k)'s first draw
    int pool_scenes = 16;       // scenes whose pairs a step samples from
    int steps_per_scene = 4;    // steps between a scene entering the pool and the next
    int lookahead = 2;          // scenes made ahead of the pool's need
    // Pairs taken from a scene: "3DMatch" (overlap > 30%), "3DLoMatch" (10–30%) or "all".
    std::string benchmark = "all";
    PrepareOptions prepare;     // FPFH + matching (cache_dir is ignored: nothing is cached)
    // Scratch folder for the scenes in the pool (each removed when it leaves); empty: a fresh
    // folder under the system's temp directory, removed at the end.
    std::filesystem::path work_dir;
    int threads = 1;            // OpenMP threads of the producer (generation and FPFH)

    void validate() const;          // InvalidArgument naming the field
    nlohmann::json to_json() const; // what a resumed run must agree on (not work_dir, threads)
};

struct SynthStreamStats {
    int scenes = 0;              // made so far
    std::size_t pairs = 0;       // matched pairs of those scenes
    double make_seconds = 0.0;   // producer time
    double wait_seconds = 0.0;   // time pool() blocked
};

class SynthStream {
   public:
    // Starts the producer at the pool of step `first_step` (a resumed run's next step).
    SynthStream(SynthStreamOptions options, std::int64_t first_step);
    ~SynthStream();  // stops the producer and removes the scratch folder
    SynthStream(const SynthStream&) = delete;
    SynthStream& operator=(const SynthStream&) = delete;

    // The pool of global step `step` (0-based, non-decreasing across calls): the pairs of its
    // scenes in scene order. Blocks until they are made; rethrows a producer error (e.g. a scene
    // with no usable pair is not an error, but an empty pool is: InvalidArgument). Scenes before
    // the pool are dropped, and with them their image files (`on_drop` gets each file first, so
    // that caches keyed by path can forget them).
    std::vector<const PairSample*> pool(std::int64_t step);
    std::function<void(const std::filesystem::path&)> on_drop;

    SynthStreamStats stats() const;
    const SynthStreamOptions& options() const { return options_; }
    // Scene k's generator seed.
    static std::uint64_t scene_seed(std::uint64_t seed, std::int64_t k);

   private:
    void produce();
    std::vector<PairSample> make_scene(std::int64_t k);
    void drop_before(std::int64_t k);

    SynthStreamOptions options_;
    std::filesystem::path work_;
    bool own_work_ = false;
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::map<std::int64_t, std::vector<PairSample>> scenes_;  // made, not yet dropped
    std::int64_t next_ = 0;        // the next scene the producer makes
    std::int64_t need_until_ = 0;  // the producer may make scenes < need_until_ + lookahead
    bool stop_ = false;
    std::exception_ptr error_;
    SynthStreamStats stats_;
    std::thread producer_;
};

}  // namespace gmf::training
