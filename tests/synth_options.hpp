// SPDX-License-Identifier: MIT
// A `gmf synth` configuration small enough for a test, shared by the generator's, the stream's and
// the pipeline's tests. Each test then sets what it studies (splits, lighting, randomisation).
#pragma once

#include <cstdint>

#include "gmf/data/synth/generator.hpp"

namespace gmf::test {

// `scenes` scenes of `fragments` fragments of `frames` frames each, rendered at width × height,
// from `seed`, on `threads` threads.
inline data::SynthOptions small_synth(int scenes, int fragments, int frames, int width, int height,
                                      std::uint64_t seed, int threads) {
    data::SynthOptions o;
    o.scenes = scenes;
    o.fragments_per_scene = fragments;
    o.frames_per_fragment = frames;
    o.width = width;
    o.height = height;
    o.seed = seed;
    o.threads = threads;
    return o;
}

}  // namespace gmf::test
