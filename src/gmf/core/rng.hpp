// SPDX-License-Identifier: MIT
// A seeded random source whose draws are identical on every platform and standard library:
// std::uniform_real_distribution and friends are implementation-defined, so a fixed seed would not
// give the same synthetic dataset or RANSAC run everywhere. SplitMix64 seeding + xoshiro256**.
#pragma once

#include <cmath>
#include <cstdint>

namespace gmf {

class Rng {
public:
    explicit Rng(std::uint64_t seed = 0) { reseed(seed); }

    void reseed(std::uint64_t seed) {
        std::uint64_t x = seed;
        for (auto& s : s_) s = splitmix(x);
        has_spare_ = false;
    }

    // An independent stream for sub-task `k` (e.g. scene k of a dataset): same seed, same stream.
    Rng fork(std::uint64_t k) const {
        return Rng(s_[0] ^ (0x9E3779B97F4A7C15ULL * (k + 1)) ^ (s_[2] << 1));
    }

    std::uint64_t next_u64() {
        const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const std::uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    // Uniform in [0, 1) with 53 random bits.
    double uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

    // Uniform integer in [0, n), n > 0, without modulo bias (Lemire's method).
    std::uint64_t index(std::uint64_t n) {
        const unsigned __int128 m = static_cast<unsigned __int128>(next_u64()) * n;
        std::uint64_t low = static_cast<std::uint64_t>(m);
        if (low < n) {
            const std::uint64_t threshold = (0 - n) % n;
            unsigned __int128 mm = m;
            while (low < threshold) {
                mm = static_cast<unsigned __int128>(next_u64()) * n;
                low = static_cast<std::uint64_t>(mm);
            }
            return static_cast<std::uint64_t>(mm >> 64);
        }
        return static_cast<std::uint64_t>(m >> 64);
    }

    // Standard normal (Marsaglia polar method).
    double normal() {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        double u, v, s;
        do {
            u = uniform(-1.0, 1.0);
            v = uniform(-1.0, 1.0);
            s = u * u + v * v;
        } while (s >= 1.0 || s == 0.0);
        const double f = std::sqrt(-2.0 * std::log(s) / s);
        spare_ = v * f;
        has_spare_ = true;
        return u * f;
    }
    double normal(double mean, double stddev) { return mean + stddev * normal(); }

private:
    static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    static std::uint64_t splitmix(std::uint64_t& x) {
        std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        return z ^ (z >> 31);
    }
    std::uint64_t s_[4];
    double spare_ = 0.0;
    bool has_spare_ = false;
};

}  // namespace gmf
