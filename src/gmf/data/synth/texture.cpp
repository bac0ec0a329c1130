// SPDX-License-Identifier: MIT
#include "gmf/data/synth/texture.hpp"

#include <algorithm>
#include <cmath>

namespace gmf::data::synth {

namespace {

std::uint64_t mix64(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

// A hash of a lattice cell in [0, 1): the noise must not depend on evaluation order, so it is a
// pure function of (ix, iy, seed) rather than a draw from an Rng.
double lattice(std::int64_t ix, std::int64_t iy, std::uint64_t seed) {
    const std::uint64_t h =
        mix64(seed ^ mix64(static_cast<std::uint64_t>(ix) * 0x9E3779B97F4A7C15ULL +
                           static_cast<std::uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL));
    return double(h >> 11) * 0x1.0p-53;
}

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

double frac(double x) { return x - std::floor(x); }

Eigen::Vector3f lerp(const Eigen::Vector3f& a, const Eigen::Vector3f& b, double t) {
    return a + float(t) * (b - a);
}

Eigen::Vector3f hsv(double h, double s, double v) {
    h = frac(h) * 6.0;
    const int i = int(h);
    const double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
    switch (i) {
        case 0:
            return {float(v), float(t), float(p)};
        case 1:
            return {float(q), float(v), float(p)};
        case 2:
            return {float(p), float(v), float(t)};
        case 3:
            return {float(p), float(q), float(v)};
        case 4:
            return {float(t), float(p), float(v)};
        default:
            return {float(v), float(p), float(q)};
    }
}

Eigen::Vector3f random_colour(Rng& rng, double s_lo, double s_hi, double v_lo, double v_hi) {
    return hsv(rng.uniform(), rng.uniform(s_lo, s_hi), rng.uniform(v_lo, v_hi));
}

Eigen::Vector3f wood_colour(Rng& rng) {
    return hsv(rng.uniform(0.05, 0.11), rng.uniform(0.35, 0.7), rng.uniform(0.3, 0.8));
}

// Image-like content: flat-coloured cells on three nested grids over a noise background, so the
// pattern has structure at several scales the way photographs and book rows have.
Eigen::Vector3f patches(const Material& m, double s, double t) {
    const double n = value_noise(s / m.period, t / m.period, m.seed, 4);
    Eigen::Vector3f colour = n < 0.5 ? lerp(m.a, m.b, 2 * n) : lerp(m.b, m.c, 2 * n - 1);
    double cell = m.period * 2.0;
    for (int level = 0; level < 3; ++level, cell *= 0.4) {
        const auto ix = static_cast<std::int64_t>(std::floor(s / cell));
        const auto iy = static_cast<std::int64_t>(std::floor(t / cell));
        const std::uint64_t lseed = m.seed + 0x51ED27ULL * std::uint64_t(level + 1);
        if (lattice(ix, iy, lseed) < 0.35) {
            colour = hsv(lattice(ix, iy, lseed + 1), 0.2 + 0.7 * lattice(ix, iy, lseed + 2),
                         0.15 + 0.8 * lattice(ix, iy, lseed + 3));
        }
    }
    return colour;
}

}  // namespace

void apply_photo(SurfaceRole role, const PhotoLibrary& photos, Rng& rng, Material& m) {
    // Every material draws the same number of values whatever it gets, so one surface's choice
    // does not shift the next one's.
    const double pick = rng.uniform();
    const std::uint64_t which = rng.index(std::max<std::size_t>(photos.size(), 1));
    const double angle_pick = rng.uniform(), angle_any = rng.uniform(0, 6.2831853);
    const std::uint64_t quarter = rng.index(4);
    const double width_pick = rng.uniform(), offset_u = rng.uniform(), offset_v = rng.uniform();
    const double tint = rng.uniform(0.7, 1.0), variation = rng.uniform(0.0, 0.05);
    if (photos.empty() || !(pick < photo_share(role))) return;
    m.pattern = Pattern::kPhoto;
    m.photo = photos[which];
    double lo = 0.3, hi = 1.2;  // metres the photo's width covers
    switch (role) {
        case SurfaceRole::kPoster:  // upright prints, now and then turned a quarter
            m.angle = angle_pick < 0.85 ? 0.0 : 1.5707963 * double(1 + quarter % 3);
            break;
        case SurfaceRole::kFurniture:  // veneers run either way
            lo = 0.3, hi = 2.0;
            m.angle = angle_pick < 0.5 ? 1.5707963 * double(quarter) : angle_any;
            break;
        case SurfaceRole::kWall:  // murals, photo wallpaper
            lo = 1.0, hi = 4.0;
            m.angle = 0.0;
            break;
        default:  // floors: rugs, stone
            lo = 0.5, hi = 3.0;
            m.angle = angle_any;
            break;
    }
    m.photo_width = lo + (hi - lo) * width_pick;
    m.offset_u = offset_u * m.photo_width;
    m.offset_v = offset_v * m.photo_width;
    m.a = Eigen::Vector3f::Constant(float(tint));
    m.variation = float(variation);
}

double photo_share(SurfaceRole role) {
    switch (role) {
        case SurfaceRole::kPoster:
            return 0.75;
        case SurfaceRole::kFurniture:
            return 0.3;
        case SurfaceRole::kWall:
            return 0.2;
        case SurfaceRole::kFloor:
            return 0.25;
        default:
            return 0.0;  // ceilings stay plain, knobs and handles too small to show a photo
    }
}

double value_noise(double x, double y, std::uint64_t seed, int octaves) {
    double sum = 0.0, norm = 0.0, amp = 1.0;
    for (int o = 0; o < octaves; ++o) {
        const double fx = std::floor(x), fy = std::floor(y);
        const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
        const double tx = smooth(x - fx), ty = smooth(y - fy);
        const std::uint64_t s = seed + 0x632BE59BD9B4E019ULL * std::uint64_t(o);
        const double v0 = lattice(ix, iy, s) + tx * (lattice(ix + 1, iy, s) - lattice(ix, iy, s));
        const double v1 =
            lattice(ix, iy + 1, s) + tx * (lattice(ix + 1, iy + 1, s) - lattice(ix, iy + 1, s));
        sum += amp * (v0 + ty * (v1 - v0));
        norm += amp;
        amp *= 0.5;
        x *= 2.0;
        y *= 2.0;
    }
    return sum / norm;
}

Eigen::Vector3f albedo(const Material& m, double u, double v) {
    const double ca = std::cos(m.angle), sa = std::sin(m.angle);
    const double s = ca * u + sa * v, t = -sa * u + ca * v;
    Eigen::Vector3f colour = m.a;
    switch (m.pattern) {
        case Pattern::kSolid:
            colour = m.a;
            break;
        case Pattern::kStripes:
            colour = frac(s / m.period) < m.duty ? m.a : m.b;
            break;
        case Pattern::kChecks: {
            const double fs = frac(s / m.period), ft = frac(t / m.period);
            const double grout = 0.04;
            if (fs < grout || ft < grout) {
                colour = m.c;
            } else {
                const auto k =
                    static_cast<std::int64_t>(std::floor(s / m.period) + std::floor(t / m.period));
                colour = (k & 1) ? m.a : m.b;
            }
            break;
        }
        case Pattern::kWood: {
            // Planks across t, grain along s, each plank with its own shade.
            const double plank = m.period * 6.0;
            const auto ip = static_cast<std::int64_t>(std::floor(t / plank));
            const double shade = 0.85 + 0.3 * lattice(ip, 7, m.seed);
            const double g = frac(t / m.period + 0.8 * value_noise(s / 0.4, t / 0.05, m.seed, 3));
            colour = lerp(m.a, m.b, smooth(std::abs(2 * g - 1))) * float(shade);
            if (frac(t / plank) < 0.02) colour = m.c;
            break;
        }
        case Pattern::kNoise: {
            const double n = value_noise(s / m.period, t / m.period, m.seed, 4);
            colour = n < 0.5 ? lerp(m.a, m.b, 2 * n) : lerp(m.b, m.c, 2 * n - 1);
            break;
        }
        case Pattern::kPatches:
            colour = patches(m, s, t);
            break;
        case Pattern::kPhoto:
            if (m.photo) {
                // Image rows run down the plane's v axis, so a photo on a wall stands upright.
                const double px_per_m = m.photo->image.width / m.photo_width;
                colour = m.a.cwiseProduct(
                    m.photo->sample((s - m.offset_u) * px_per_m, (m.offset_v - t) * px_per_m));
            }
            break;
    }
    const double lf = value_noise(u / 0.7, v / 0.7, m.seed ^ 0xABCDEFULL, 2);
    colour *= float(1.0 + m.variation * (2.0 * lf - 1.0));
    return colour.cwiseMax(0.0f).cwiseMin(1.0f);
}

Material random_material(SurfaceRole role, Rng& rng) {
    Material m;
    m.seed = rng.next_u64();
    m.angle = rng.uniform() < 0.5 ? 0.0 : (rng.uniform() < 0.5 ? 1.5707963 : rng.uniform(0, 3.14));
    m.variation = float(rng.uniform(0.02, 0.12));
    const double r = rng.uniform();
    switch (role) {
        case SurfaceRole::kWall:
            m.a = random_colour(rng, 0.0, 0.45, 0.55, 0.95);
            m.b = random_colour(rng, 0.1, 0.6, 0.4, 0.9);
            m.c = random_colour(rng, 0.0, 0.3, 0.3, 0.8);
            if (r < 0.5) {
                m.pattern = Pattern::kSolid;
            } else if (r < 0.7) {
                m.pattern = Pattern::kStripes;
                m.period = rng.uniform(0.05, 0.4);
                m.duty = rng.uniform(0.2, 0.8);
                m.angle = 1.5707963;  // vertical wallpaper bands
            } else {
                m.pattern = Pattern::kNoise;
                m.period = rng.uniform(0.1, 0.8);
            }
            break;
        case SurfaceRole::kFloor:
            if (r < 0.45) {
                m.pattern = Pattern::kWood;
                m.a = wood_colour(rng);
                m.b = wood_colour(rng);
                m.c = m.a * 0.5f;
                m.period = rng.uniform(0.01, 0.04);
            } else if (r < 0.75) {
                m.pattern = Pattern::kChecks;
                m.a = random_colour(rng, 0.0, 0.5, 0.3, 0.95);
                m.b = rng.uniform() < 0.5 ? m.a * 0.8f : random_colour(rng, 0.0, 0.5, 0.3, 0.9);
                m.c = random_colour(rng, 0.0, 0.2, 0.2, 0.7);
                m.period = rng.uniform(0.2, 0.6);
            } else {
                m.pattern = Pattern::kNoise;
                m.a = random_colour(rng, 0.1, 0.6, 0.15, 0.6);
                m.b = random_colour(rng, 0.1, 0.6, 0.2, 0.7);
                m.c = random_colour(rng, 0.1, 0.6, 0.3, 0.8);
                m.period = rng.uniform(0.03, 0.3);
            }
            break;
        case SurfaceRole::kCeiling:
            m.pattern = Pattern::kSolid;
            m.a = random_colour(rng, 0.0, 0.1, 0.8, 0.98);
            break;
        case SurfaceRole::kFurniture:
            m.a = random_colour(rng, 0.05, 0.9, 0.15, 0.95);
            m.b = random_colour(rng, 0.05, 0.9, 0.15, 0.95);
            m.c = random_colour(rng, 0.05, 0.9, 0.15, 0.95);
            if (r < 0.3) {
                m.pattern = Pattern::kSolid;
            } else if (r < 0.55) {
                m.pattern = Pattern::kWood;
                m.a = wood_colour(rng);
                m.b = wood_colour(rng);
                m.c = m.a * 0.6f;
                m.period = rng.uniform(0.008, 0.03);
            } else if (r < 0.7) {
                m.pattern = Pattern::kStripes;
                m.period = rng.uniform(0.03, 0.25);
                m.duty = rng.uniform(0.2, 0.8);
            } else if (r < 0.8) {
                m.pattern = Pattern::kChecks;
                m.period = rng.uniform(0.04, 0.2);
            } else if (r < 0.9) {
                m.pattern = Pattern::kNoise;
                m.period = rng.uniform(0.03, 0.3);
            } else {
                m.pattern = Pattern::kPatches;
                m.period = rng.uniform(0.05, 0.2);
            }
            break;
        case SurfaceRole::kDetail:
            m.pattern = Pattern::kSolid;
            m.a = random_colour(rng, 0.0, 0.8, 0.05, 0.95);
            break;
        case SurfaceRole::kPoster:
            m.pattern = Pattern::kPatches;
            m.a = random_colour(rng, 0.1, 0.9, 0.1, 0.95);
            m.b = random_colour(rng, 0.1, 0.9, 0.1, 0.95);
            m.c = random_colour(rng, 0.1, 0.9, 0.1, 0.95);
            m.period = rng.uniform(0.04, 0.15);
            break;
    }
    return m;
}

}  // namespace gmf::data::synth
