// SPDX-License-Identifier: MIT
#include "gmf/data/synth/lighting.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::data::synth {

namespace {

// Planck's spectral radiance up to a constant: lambda^-5 / (exp(c2 / (lambda T)) - 1).
double planck(double lambda_m, double kelvin) {
    constexpr double c2 = 1.438777e-2;  // m K, second radiation constant
    return std::pow(lambda_m, -5.0) / std::expm1(c2 / (lambda_m * kelvin));
}

std::string str(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

}  // namespace

Lighting scene_lighting(const Scene& scene, double ambient) {
    Lighting l;
    l.position = scene.light;
    l.ambient = ambient;
    return l;
}

void LightingChangeOptions::validate() const {
    auto fail = [](const std::string& field, double v, const char* rule) {
        throw InvalidArgument("LightingChangeOptions." + field + " = " + str(v) + ": " + rule);
    };
    if (!(kelvin_min >= 1000.0 && kelvin_min <= 20000.0))
        fail("kelvin_min", kelvin_min, "must be in [1000, 20000] K");
    if (!(kelvin_max >= kelvin_min && kelvin_max <= 20000.0))
        fail("kelvin_max", kelvin_max, "must be in [kelvin_min, 20000] K");
    if (!(intensity_sigma >= 0.0 && intensity_sigma <= 2.0))
        fail("intensity_sigma", intensity_sigma, "must be in [0, 2]");
    if (!(shift_m >= 0.0 && shift_m <= 5.0)) fail("shift_m", shift_m, "must be in [0, 5] m");
    if (!(exposure_sigma >= 0.0 && exposure_sigma <= 1.0))
        fail("exposure_sigma", exposure_sigma, "must be in [0, 1]");
}

Eigen::Vector3f blackbody_tint(double kelvin) {
    const double lambda[3] = {610e-9, 550e-9, 465e-9};
    Eigen::Vector3d t;
    for (int c = 0; c < 3; ++c)
        t[c] = std::sqrt(planck(lambda[c], kelvin) / planck(lambda[c], 6500.0));
    t /= 0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2];
    return t.cast<float>();
}

Lighting vary_lighting(const Lighting& base, const LightingChangeOptions& o, Rng& rng) {
    Lighting l = base;
    l.kelvin = rng.uniform(o.kelvin_min, o.kelvin_max);
    l.colour = base.colour.cwiseProduct(blackbody_tint(l.kelvin));
    l.intensity = base.intensity * std::exp(o.intensity_sigma * rng.normal());
    // A lamp elsewhere in the room (or daylight from another side): a horizontal move; the
    // height stays, so the light stays under the ceiling.
    l.position.x() += o.shift_m * rng.normal();
    l.position.y() += o.shift_m * rng.normal();
    l.exposure = base.exposure * std::exp(o.exposure_sigma * rng.normal());
    return l;
}

}  // namespace gmf::data::synth
