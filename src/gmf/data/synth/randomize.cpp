// SPDX-License-Identifier: MIT
#include "gmf/data/synth/randomize.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::data::synth {

namespace {

std::string str(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

void check(const char* field, const Range& r, double min, double max, bool open_min = false) {
    const bool ok = r.lo <= r.hi && (open_min ? r.lo > min : r.lo >= min) && r.hi <= max;
    if (!ok)
        throw InvalidArgument(std::string("RandomizeOptions.") + field + " = [" + str(r.lo) + ", " +
                              str(r.hi) + "]: must be a range within " + (open_min ? "(" : "[") +
                              str(min) + ", " + str(max) + "]");
}

void check(const char* field, const IntRange& r, int min, int max) {
    if (!(r.lo <= r.hi && r.lo >= min && r.hi <= max))
        throw InvalidArgument(std::string("RandomizeOptions.") + field + " = [" +
                              std::to_string(r.lo) + ", " + std::to_string(r.hi) +
                              "]: must be a range within [" + std::to_string(min) + ", " +
                              std::to_string(max) + "]");
}

int draw(const IntRange& r, Rng& rng) {
    return r.lo + int(rng.index(std::uint64_t(r.hi - r.lo + 1)));
}

double draw(const Range& r, Rng& rng) { return rng.uniform(r.lo, r.hi); }

}  // namespace

void RandomizeOptions::validate() const {
    // The domains are those of the fields the values go to (SceneOptions, SensorOptions,
    // SynthOptions::validate), so that a drawn scene is always a valid one.
    check("clutter", clutter, 0.0, 4.0, true);
    check("noise_scale", noise_scale, 0.0, 10.0);
    check("hole_rate", hole_rate, 0.0, 50.0);
    check("fragment_step_deg", fragment_step_deg, 0.0, 180.0, true);
    check("repeated_groups", repeated_groups, 1, 8);
    check("repeated_min", repeated_min, 2, 8);
    check("repeated_extra", repeated_extra, 0, 6);
    if (repeated_min.hi + repeated_extra.hi > 8)
        throw InvalidArgument("RandomizeOptions.repeated_extra = [" +
                              std::to_string(repeated_extra.lo) + ", " +
                              std::to_string(repeated_extra.hi) +
                              "]: repeated_min.hi + repeated_extra.hi must be <= 8");
    check("light_offset", light_offset, 0.0, 0.5);
    check("light_drop", light_drop, 0.0, 1.5);
    check("light_intensity", light_intensity, 0.0, 10.0, true);
    check("ambient", ambient, 0.0, 1.0);
    check("camera_height", camera_height, 0.5, 2.2);
}

SceneVariation draw_scene_variation(const RandomizeOptions& o, Rng& rng) {
    SceneVariation v;
    v.clutter = draw(o.clutter, rng);
    v.noise_scale = draw(o.noise_scale, rng);
    v.hole_rate = draw(o.hole_rate, rng);
    v.fragment_step_deg = draw(o.fragment_step_deg, rng);
    v.repeated_groups = draw(o.repeated_groups, rng);
    v.repeated_min = draw(o.repeated_min, rng);
    v.repeated_max = v.repeated_min + draw(o.repeated_extra, rng);
    for (int a = 0; a < 2; ++a) {
        const double sign = rng.uniform() < 0.5 ? -1.0 : 1.0;
        v.light_offset[a] = sign * draw(o.light_offset, rng);
    }
    v.light_drop = draw(o.light_drop, rng);
    // Log-uniform: halving and doubling the light are equally likely.
    v.light_intensity =
        std::exp(rng.uniform(std::log(o.light_intensity.lo), std::log(o.light_intensity.hi)));
    v.ambient = draw(o.ambient, rng);
    v.camera_height = draw(o.camera_height, rng);
    return v;
}

}  // namespace gmf::data::synth
