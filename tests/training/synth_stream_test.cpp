// SPDX-License-Identifier: MIT
// Training from scenes made on the fly (issue 16 item 3): the pool of a step depends on the step
// alone, scenes enter and leave it on schedule with their files, and a run resumed from last.pt
// continues with the same losses as the run that never stopped.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/generator.hpp"
#include "gmf/training/synth_stream.hpp"
#include "gmf/training/trainer.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"
#include "synth_options.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Small scenes (4 fragments of 2 frames at 128×96): ~1 s each.
SynthStreamOptions tiny_stream(const fs::path& dir) {
    SynthStreamOptions o;
    o.synth.fragments_per_scene = 4;
    o.synth.frames_per_fragment = 2;
    o.synth.width = 128;
    o.synth.height = 96;
    o.seed = 5;
    o.pool_scenes = 2;
    o.steps_per_scene = 2;
    o.lookahead = 1;
    o.work_dir = dir;
    return o;
}

std::set<std::string> scenes_of(const std::vector<const PairSample*>& pool) {
    std::set<std::string> s;
    for (const PairSample* p : pool) s.insert(p->scene);
    return s;
}

TEST(SynthStream, ThePoolOfAStepDependsOnTheStepAlone) {
    const fs::path dir = test::scratch_dir();
    std::vector<std::vector<PairSample>> seen;  // copies of pools at steps 0, 2, 4
    {
        SynthStream s(tiny_stream(dir / "a"), 0);
        for (const std::int64_t step : {0, 1, 2, 4}) {
            const auto pool = s.pool(step);
            ASSERT_FALSE(pool.empty());
            const std::int64_t first = step / 2;
            EXPECT_EQ(scenes_of(pool), (std::set<std::string>{"stream-" + std::to_string(first),
                                                              "stream-" + std::to_string(first + 1)}))
                << step;
            for (const PairSample* p : pool) {
                // Views stay while the scene is in the pool; the clouds are gone after matching.
                EXPECT_TRUE(fs::exists(p->src_image)) << p->src_image;
                EXPECT_GT(p->correspondences.size(), 10u);
                EXPECT_GT(p->overlap, 0.1);
            }
            if (step != 1) {
                seen.emplace_back();
                for (const PairSample* p : pool) seen.back().push_back(*p);
            }
        }
        EXPECT_THROW(s.pool(0), InvalidArgument);  // steps do not go back
        // Scene 0 left at step 2, scene 1 at step 4: their folders with it.
        EXPECT_FALSE(fs::exists(dir / "a" / "scene-0"));
        EXPECT_FALSE(fs::exists(dir / "a" / "scene-1"));
        EXPECT_TRUE(fs::exists(dir / "a" / "scene-2"));
        const SynthStreamStats st = s.stats();
        EXPECT_GE(st.scenes, 4);
        EXPECT_GT(st.make_seconds, 0.0);
    }
    EXPECT_FALSE(fs::exists(dir / "a" / "scene-2"));  // the stream cleans up after itself
    // A stream that starts at step 2 (a resumed run) serves the same pairs at steps 2 and 4.
    SynthStream r(tiny_stream(dir / "b"), 2);
    for (const auto& [step, want] : {std::pair{2, &seen[1]}, std::pair{4, &seen[2]}}) {
        const auto pool = r.pool(step);
        ASSERT_EQ(pool.size(), want->size()) << step;
        for (size_t k = 0; k < pool.size(); ++k) {
            EXPECT_EQ(pool[k]->scene, (*want)[k].scene);
            EXPECT_EQ(pool[k]->i, (*want)[k].i);
            EXPECT_EQ(pool[k]->j, (*want)[k].j);
            EXPECT_TRUE(pool[k]->T_gt.isApprox((*want)[k].T_gt, 0));
            ASSERT_EQ(pool[k]->correspondences.size(), (*want)[k].correspondences.size());
            EXPECT_EQ(pool[k]->correspondences.src, (*want)[k].correspondences.src);
        }
    }
    // Different scenes for different seeds.
    SynthStreamOptions other = tiny_stream(dir / "c");
    other.seed = 6;
    SynthStream c(other, 0);
    EXPECT_NE(c.pool(0).front()->correspondences.src, seen[0].front().correspondences.src);
}

TEST(SynthStream, ARunResumedMidStreamEqualsTheUninterruptedOne) {
    const fs::path dir = test::scratch_dir();
    // Only the val split of this dataset is read.
    data::SynthOptions val = test::small_synth(1, 4, 2, 128, 96, 77, 1);
    val.train_fraction = 0.0;
    val.val_fraction = 1.0;
    data::generate_synthetic_dataset(dir / "val", val, false);

    const auto options = [&](const fs::path& out) {
        TrainOptions o = fixtures::tiny_options("pointdsc", out);
        o.dataset = dir / "val";
        o.stream = true;
        o.stream_options = tiny_stream(fs::path());  // a temp folder of its own
        o.epochs = 2;
        o.steps_per_epoch = 3;  // 1.5 scenes an epoch: the resume starts mid-scene
        o.batch_size = 2;
        o.max_val_pairs = 2;
        return o;
    };
    const TrainResult full = train(options(dir / "full"));
    TrainOptions first = options(dir / "split");
    first.epochs = 1;
    train(first);
    TrainOptions rest = options(dir / "split");
    rest.resume = true;
    const TrainResult resumed = train(rest);
    ASSERT_EQ(full.epochs.size(), 2u);
    ASSERT_EQ(resumed.epochs.size(), 2u);
    for (size_t e = 0; e < 2; ++e) {
        EXPECT_EQ(full.epochs[e].step_losses, resumed.epochs[e].step_losses) << e;
        EXPECT_EQ(full.epochs[e].val_rr, resumed.epochs[e].val_rr) << e;
    }
    EXPECT_EQ(full.train_pairs, 0u);  // none from the dataset
    EXPECT_GT(full.val_pairs, 0u);

    // The stream's options are part of the run: a resume with others is refused by name.
    TrainOptions changed = options(dir / "split");
    changed.resume = true;
    changed.epochs = 3;
    changed.stream_options.seed = 9;
    try {
        train(changed);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("stream"));
    }
    TrainOptions no_steps = options(dir / "x");
    no_steps.steps_per_epoch = 0;
    EXPECT_THROW(no_steps.validate(), InvalidArgument);
}

}  // namespace
}  // namespace gmf::training
