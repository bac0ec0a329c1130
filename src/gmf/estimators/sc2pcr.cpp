// SPDX-License-Identifier: MIT
#include "gmf/estimators/sc2pcr.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/geometry/procrustes.hpp"

namespace gmf::estimators {

void SC2PCROptions::validate() const {
    const auto positive = [](double v, const char* name) {
        if (!(v > 0) || !std::isfinite(v)) {
            throw InvalidArgument(std::string("SC2PCROptions.") + name + " = " +
                                  std::to_string(v) + ": must be finite and > 0");
        }
    };
    const auto zero_or_positive = [](double v, const char* name) {
        if (!(v >= 0) || !std::isfinite(v)) {
            throw InvalidArgument(std::string("SC2PCROptions.") + name + " = " +
                                  std::to_string(v) + ": must be finite and >= 0 (0 = the "
                                  "inlier threshold)");
        }
    };
    positive(inlier_threshold, "inlier_threshold");
    zero_or_positive(compatibility_threshold, "compatibility_threshold");
    zero_or_positive(refine_threshold, "refine_threshold");
    positive(nms_radius, "nms_radius");
    if (!(seed_ratio > 0 && seed_ratio <= 1)) {
        throw InvalidArgument("SC2PCROptions.seed_ratio = " + std::to_string(seed_ratio) +
                              ": must be in (0, 1]");
    }
    if (max_correspondences < 3) {
        throw InvalidArgument("SC2PCROptions.max_correspondences = " +
                              std::to_string(max_correspondences) + ": must be >= 3");
    }
    if (k1 < 3 || k2 < 3 || k2 > k1) {
        throw InvalidArgument("SC2PCROptions.k1 = " + std::to_string(k1) + ", k2 = " +
                              std::to_string(k2) + ": need 3 <= k2 <= k1");
    }
    if (power_iterations < 1 || refine_iterations < 0) {
        throw InvalidArgument("SC2PCROptions.power_iterations = " +
                              std::to_string(power_iterations) + ", refine_iterations = " +
                              std::to_string(refine_iterations) + ": need >= 1 and >= 0");
    }
}

namespace {

// The correspondences SC²-PCR works on, as floats (the authors' precision), structure of arrays.
struct Points {
    std::vector<float> px, py, pz, qx, qy, qz;
    std::size_t size() const { return px.size(); }
    float cross(std::size_t i, std::size_t j) const {
        const float ds = std::sqrt((px[i] - px[j]) * (px[i] - px[j]) +
                                   (py[i] - py[j]) * (py[i] - py[j]) +
                                   (pz[i] - pz[j]) * (pz[i] - pz[j]));
        const float dt = std::sqrt((qx[i] - qx[j]) * (qx[i] - qx[j]) +
                                   (qy[i] - qy[j]) * (qy[i] - qy[j]) +
                                   (qz[i] - qz[j]) * (qz[i] - qz[j]));
        return std::abs(ds - dt);
    }
};

// The first-order graph: for each correspondence, the compatible others (cross < d) with their
// soft measure 1 - cross²/d², the "tight" ones (cross < d/2) as a bit row, and the source
// neighbours within the NMS radius.
struct Graph {
    std::vector<std::vector<std::uint32_t>> compatible;
    std::vector<std::vector<float>> soft;
    std::vector<std::vector<std::uint32_t>> near;
    std::size_t words = 0;
    std::vector<std::uint64_t> tight;  // row i at [i * words, (i + 1) * words)

    const std::uint64_t* tight_row(std::size_t i) const { return tight.data() + i * words; }
};

// Row i of the length differences |‖p_i − p_j‖ − ‖q_i − q_j‖| and the squared source lengths, for
// every j: the O(N²) part, written as one flat loop so that it vectorises (hand-dispatched to the
// widest unit this CPU has; the lanes compute the scalar expressions exactly).
__attribute__((target_clones("avx512f", "avx2", "default"))) void row_lengths(
    const float* px, const float* py, const float* pz, const float* qx, const float* qy,
    const float* qz, std::size_t n, std::size_t i, float* cross, float* source_sq) {
    const float xi = px[i], yi = py[i], zi = pz[i], ui = qx[i], vi = qy[i], wi = qz[i];
    for (std::size_t j = 0; j < n; ++j) {
        const float sx = xi - px[j], sy = yi - py[j], sz = zi - pz[j];
        const float tx = ui - qx[j], ty = vi - qy[j], tz = wi - qz[j];
        const float ss = sx * sx + sy * sy + sz * sz;
        cross[j] = std::abs(std::sqrt(ss) - std::sqrt(tx * tx + ty * ty + tz * tz));
        source_sq[j] = ss;
    }
}

Graph build_graph(const Points& pts, float d, float nms_radius) {
    const std::size_t n = pts.size();
    Graph g;
    g.compatible.resize(n);
    g.soft.resize(n);
    g.near.resize(n);
    g.words = (n + 63) / 64;
    g.tight.assign(n * g.words, 0);
    const float d2 = d * d, half = d / 2, r2 = nms_radius * nms_radius;
#pragma omp parallel
    {
        std::vector<float> cross(n), source_sq(n), soft(n);
        std::vector<std::uint32_t> compatible(n), near(n);
#pragma omp for schedule(dynamic, 16)
        for (std::int64_t si = 0; si < std::int64_t(n); ++si) {
            const auto i = std::size_t(si);
            row_lengths(pts.px.data(), pts.py.data(), pts.pz.data(), pts.qx.data(),
                        pts.qy.data(), pts.qz.data(), n, i, cross.data(), source_sq.data());
            // Branch-free compaction: every j is written, the end moves only for a kept one.
            cross[i] = d;  // not its own neighbour
            source_sq[i] = r2;
            std::size_t m = 0, k = 0;
            for (std::size_t j = 0; j < n; ++j) {
                compatible[m] = std::uint32_t(j);
                soft[m] = 1.0f - cross[j] * cross[j] / d2;
                m += cross[j] < d;
                near[k] = std::uint32_t(j);
                k += source_sq[j] < r2;
            }
            std::uint64_t* tight = g.tight.data() + i * g.words;
            tight[i / 64] |= std::uint64_t(1) << (i % 64);
            for (std::size_t e = 0; e < m; ++e) {
                const std::uint32_t j = compatible[e];
                if (cross[j] < half) tight[j / 64] |= std::uint64_t(1) << (j % 64);
            }
            g.compatible[i].assign(compatible.begin(), compatible.begin() + std::ptrdiff_t(m));
            g.soft[i].assign(soft.begin(), soft.begin() + std::ptrdiff_t(m));
            g.near[i].assign(near.begin(), near.begin() + std::ptrdiff_t(k));
        }
    }
    return g;
}

// torch.allclose's default test, the authors' early stop of the power iteration.
bool all_close(const std::vector<double>& a, const std::vector<double>& b) {
    for (std::size_t i = 0; i < a.size(); ++i) {
        if (std::abs(a[i] - b[i]) > 1e-8 + 1e-5 * std::abs(b[i])) return false;
    }
    return true;
}

// The leading eigenvector of a symmetric non-negative matrix by power iteration from ones, each
// step normalised as the authors do (v / (|v| + 1e-6)). `multiply` computes M v.
template <class Multiply>
std::vector<double> leading_eigenvector(std::size_t n, int iterations, Multiply multiply) {
    std::vector<double> v(n, 1.0), next(n);
    for (int it = 0; it < iterations; ++it) {
        multiply(v, next);
        double norm = 0;
        for (double x : next) norm += x * x;
        norm = std::sqrt(norm) + 1e-6;
        for (double& x : next) x /= norm;
        const bool converged = all_close(next, v);
        v.swap(next);
        if (converged) break;
    }
    return v;
}

// Indices [0, n) sorted by key descending, ties by index ascending.
template <class Key>
std::vector<std::uint32_t> ranked(std::size_t n, Key key) {
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return key(a) > key(b); });
    return order;
}

// The x86-64 baseline has no popcount instruction (the library call was a fifth of the time);
// with AVX-512 VPOPCNTDQ the loop vectorises. One body, compiled three ways, picked once.
__attribute__((always_inline)) inline std::size_t popcount_and_body(const std::uint64_t* a,
                                                                    const std::uint64_t* b,
                                                                    std::size_t words) {
    std::size_t count = 0;
    for (std::size_t w = 0; w < words; ++w) count += std::size_t(__builtin_popcountll(a[w] & b[w]));
    return count;
}
__attribute__((target("avx512f,avx512vpopcntdq"))) std::size_t popcount_and_vpopcnt(
    const std::uint64_t* a, const std::uint64_t* b, std::size_t words) {
    return popcount_and_body(a, b, words);
}
__attribute__((target("popcnt"))) std::size_t popcount_and_popcnt(const std::uint64_t* a,
                                                                  const std::uint64_t* b,
                                                                  std::size_t words) {
    return popcount_and_body(a, b, words);
}
std::size_t popcount_and_baseline(const std::uint64_t* a, const std::uint64_t* b,
                                  std::size_t words) {
    return popcount_and_body(a, b, words);
}
using PopcountAnd = std::size_t (*)(const std::uint64_t*, const std::uint64_t*, std::size_t);
const PopcountAnd popcount_and = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512vpopcntdq")) return &popcount_and_vpopcnt;
    if (__builtin_cpu_supports("popcnt")) return &popcount_and_popcnt;
    return &popcount_and_baseline;
}();

struct Hypothesis {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    std::size_t inliers = 0;
    bool valid = false;
};

std::size_t count_inliers(const Points& pts, const Eigen::Matrix4d& T, double tau) {
    const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
    const float tau2 = float(tau * tau);
    std::size_t n = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        const Eigen::Vector3f p(pts.px[i], pts.py[i], pts.pz[i]);
        const Eigen::Vector3f e = R * p + t - Eigen::Vector3f(pts.qx[i], pts.qy[i], pts.qz[i]);
        n += e.squaredNorm() < tau2;
    }
    return n;
}

// One seed's hypothesis: the two-stage consensus set and its spectrally weighted Kabsch fit.
Hypothesis seed_hypothesis(const Points& pts, const Graph& g, std::uint32_t seed,
                           const SC2PCROptions& o, float d) {
    // Stage 1: the k1 correspondences of highest second-order measure with the seed (the seed
    // itself among them: nothing shares more tight neighbours with it than it does).
    const std::vector<std::uint32_t>& compatible = g.compatible[seed];
    std::vector<std::pair<std::size_t, std::uint32_t>> candidates;  // (measure, index)
    candidates.reserve(compatible.size() + 1);
    const std::uint64_t* seed_row = g.tight_row(seed);
    for (std::uint32_t j : compatible) {
        candidates.emplace_back(popcount_and(seed_row, g.tight_row(j), g.words), j);
    }
    candidates.emplace_back(popcount_and(seed_row, seed_row, g.words), seed);
    const std::size_t m1 = std::min(candidates.size(), std::size_t(o.k1));
    std::partial_sort(candidates.begin(), candidates.begin() + std::ptrdiff_t(m1),
                      candidates.end(), [](const auto& a, const auto& b) {
                          return a.first > b.first || (a.first == b.first && a.second < b.second);
                      });
    std::vector<std::uint32_t> set1(m1);
    for (std::size_t a = 0; a < m1; ++a) set1[a] = candidates[a].second;

    // Stage 2: the k2 of those most second-order compatible with the first, within the set.
    std::vector<std::uint8_t> hard(m1 * m1);
    for (std::size_t a = 0; a < m1; ++a)
        for (std::size_t b = 0; b < m1; ++b)
            hard[a * m1 + b] = a == b || pts.cross(set1[a], set1[b]) < d;
    std::vector<int> local(m1, 0);
    for (std::size_t b = 0; b < m1; ++b)
        for (std::size_t k = 0; k < m1; ++k) local[b] += hard[k] * hard[k * m1 + b];
    const std::vector<std::uint32_t> order2 = ranked(m1, [&](std::uint32_t b) { return local[b]; });
    const std::size_t m2 = std::min(m1, std::size_t(o.k2));
    std::vector<std::uint32_t> set2(m2);
    for (std::size_t a = 0; a < m2; ++a) set2[a] = set1[order2[a]];

    // Spectral weights over the soft measure (zero diagonal), then the weighted fit.
    std::vector<double> soft(m2 * m2, 0.0);
    const double dd = double(d) * double(d);
    for (std::size_t a = 0; a < m2; ++a)
        for (std::size_t b = 0; b < m2; ++b)
            if (a != b) {
                const double c = pts.cross(set2[a], set2[b]);
                soft[a * m2 + b] = std::max(0.0, 1.0 - c * c / dd);
            }
    std::vector<double> w = leading_eigenvector(
        m2, o.power_iterations, [&](const std::vector<double>& v, std::vector<double>& out) {
            for (std::size_t a = 0; a < m2; ++a) {
                double s = 0;
                for (std::size_t b = 0; b < m2; ++b) s += soft[a * m2 + b] * v[b];
                out[a] = s;
            }
        });
    const double total = std::accumulate(w.begin(), w.end(), 0.0) + 1e-6;
    std::vector<Eigen::Vector3d> src(m2), tgt(m2);
    for (std::size_t a = 0; a < m2; ++a) {
        w[a] = std::max(0.0, w[a] / total);
        const std::uint32_t i = set2[a];
        src[a] = {pts.px[i], pts.py[i], pts.pz[i]};
        tgt[a] = {pts.qx[i], pts.qy[i], pts.qz[i]};
    }
    Hypothesis h;
    const geometry::ProcrustesResult fit = geometry::weighted_procrustes(src, tgt, &w);
    if (!fit.valid) return h;
    h.T = fit.T_tgt_src;
    h.inliers = count_inliers(pts, h.T, o.inlier_threshold);
    h.valid = true;
    return h;
}

// The authors' post-refinement: refit on the inliers, weighted 1 / (1 + (r/τ)²), until their
// number stops changing.
Eigen::Matrix4d refine(const Points& pts, Eigen::Matrix4d T, double tau, int iterations) {
    std::size_t previous = 0;
    for (int it = 0; it < iterations; ++it) {
        std::vector<Eigen::Vector3d> src, tgt;
        std::vector<double> w;
        for (std::size_t i = 0; i < pts.size(); ++i) {
            const Eigen::Vector3d p(pts.px[i], pts.py[i], pts.pz[i]);
            const Eigen::Vector3d q(pts.qx[i], pts.qy[i], pts.qz[i]);
            const double r = (T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>() - q).norm();
            if (r < tau) {
                src.push_back(p);
                tgt.push_back(q);
                w.push_back(1.0 / (1.0 + (r / tau) * (r / tau)));
            }
        }
        if (src.size() == previous) break;
        previous = src.size();
        const geometry::ProcrustesResult fit = geometry::weighted_procrustes(src, tgt, &w);
        if (!fit.valid) break;
        T = fit.T_tgt_src;
    }
    return T;
}

// The first `count` of: the local maxima of `score` within the NMS radius, strongest first, then
// the other correspondences, strongest first (ties to the lower index).
std::vector<std::uint32_t> nms_seeds(const Graph& g, const std::vector<double>& score,
                                     std::size_t count) {
    const std::size_t n = score.size();
    std::vector<std::uint8_t> local_max(n, 1);
    for (std::size_t i = 0; i < n; ++i)
        for (std::uint32_t j : g.near[i])
            if (score[i] < score[j]) local_max[i] = 0;
    std::vector<std::uint32_t> order = ranked(n, [&](std::uint32_t i) {
        return std::pair<int, double>(local_max[i], score[i]);
    });
    order.resize(std::min(count, n));
    return order;
}

// Everything the final choice needs: the worked-on correspondences, their graph and every seed's
// hypothesis; `reason` says why there are none (too few, degenerate) before any seed ran.
struct SC2Search {
    Points pts;
    std::vector<std::size_t> used;  // input row of each correspondence worked on
    std::vector<std::uint32_t> seeds;
    std::vector<Hypothesis> hypotheses;
    std::string reason;
};

SC2Search sc2_search(const Correspondences& c, const SC2PCROptions& options,
              const std::vector<double>* extra_seed_scores) {
    options.validate();
    validate_correspondences(c, "sc2pcr");
    if (extra_seed_scores) {
        if (extra_seed_scores->size() != c.size()) {
            throw InvalidArgument("sc2pcr: " + std::to_string(extra_seed_scores->size()) +
                                  " seed scores for " + std::to_string(c.size()) +
                                  " correspondences");
        }
        for (std::size_t i = 0; i < c.size(); ++i) {
            if (!std::isfinite((*extra_seed_scores)[i])) {
                throw InvalidArgument("sc2pcr: seed score " + std::to_string(i) +
                                      " is not finite");
            }
        }
    }
    SC2Search out;
    if (c.size() < 3) {
        out.reason = "sc2pcr: " + std::to_string(c.size()) + " correspondences; need at least 3";
        return out;
    }
    for (const auto& [pts, which] : {std::pair{&c.src, "source"}, std::pair{&c.tgt, "target"}}) {
        const std::string why = geometry::point_set_degeneracy(*pts, which);
        if (!why.empty()) {
            out.reason = "sc2pcr: " + why;
            return out;
        }
    }
    const float d = float(options.compatibility_threshold > 0 ? options.compatibility_threshold
                                                              : options.inlier_threshold);

    // At most max_correspondences, evenly spread over the input order.
    const std::size_t n = std::min(c.size(), options.max_correspondences);
    Points& pts = out.pts;
    for (auto* v : {&pts.px, &pts.py, &pts.pz, &pts.qx, &pts.qy, &pts.qz}) v->resize(n);
    out.used.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t i = out.used[k] = k * c.size() / n;
        pts.px[k] = float(c.src[i].x());
        pts.py[k] = float(c.src[i].y());
        pts.pz[k] = float(c.src[i].z());
        pts.qx[k] = float(c.tgt[i].x());
        pts.qy[k] = float(c.tgt[i].y());
        pts.qz[k] = float(c.tgt[i].z());
    }
    const Graph g = build_graph(pts, d, float(options.nms_radius));

    // Seeds: the leading eigenvector of the soft first-order matrix (its diagonal is 1), local
    // maxima within the NMS radius first, strongest first.
    const std::vector<double> score = leading_eigenvector(
        n, options.power_iterations, [&](const std::vector<double>& v, std::vector<double>& o) {
#pragma omp parallel for schedule(dynamic, 64)
            for (std::int64_t si = 0; si < std::int64_t(n); ++si) {
                const auto i = std::size_t(si);
                double s = v[i];
                for (std::size_t e = 0; e < g.compatible[i].size(); ++e)
                    s += double(g.soft[i][e]) * v[g.compatible[i][e]];
                o[i] = s;
            }
        });
    const std::size_t num_seeds =
        std::max<std::size_t>(1, std::size_t(double(n) * options.seed_ratio));
    out.seeds = nms_seeds(g, score, num_seeds);
    if (extra_seed_scores) {
        // Seeds of the caller's scores too (a learned classifier's), the ones not already in.
        std::vector<double> extra(n);
        for (std::size_t k = 0; k < n; ++k) extra[k] = (*extra_seed_scores)[out.used[k]];
        std::vector<std::uint8_t> taken(n, 0);
        for (std::uint32_t i : out.seeds) taken[i] = 1;
        for (std::uint32_t i : nms_seeds(g, extra, num_seeds))
            if (!taken[i]) out.seeds.push_back(i);
    }

    out.hypotheses.resize(out.seeds.size());
#pragma omp parallel for schedule(dynamic, 4)
    for (std::int64_t s = 0; s < std::int64_t(out.seeds.size()); ++s) {
        out.hypotheses[std::size_t(s)] =
            seed_hypothesis(pts, g, out.seeds[std::size_t(s)], options, d);
    }
    return out;
}

// The valid hypotheses of a search, in seed order.
std::vector<SC2PCRHypothesis> search_hypotheses(const SC2Search& s) {
    std::vector<SC2PCRHypothesis> out;
    for (std::size_t k = 0; k < s.hypotheses.size(); ++k) {
        if (!s.hypotheses[k].valid) continue;
        out.push_back({s.hypotheses[k].T, s.hypotheses[k].inliers, s.used[s.seeds[k]]});
    }
    return out;
}

}  // namespace

std::vector<SC2PCRHypothesis> sc2pcr_hypotheses(const Correspondences& c,
                                                const SC2PCROptions& options,
                                                const std::vector<double>* extra_seed_scores) {
    return search_hypotheses(sc2_search(c, options, extra_seed_scores));
}

RegistrationResult sc2pcr(const Correspondences& c, const SC2PCROptions& options,
                          const std::vector<double>* extra_seed_scores,
                          std::vector<SC2PCRHypothesis>* hypotheses) {
    const SC2Search s = sc2_search(c, options, extra_seed_scores);
    if (hypotheses) *hypotheses = search_hypotheses(s);
    RegistrationResult result;
    result.inlier_mask.assign(c.size(), 0);
    if (!s.reason.empty()) {
        result.reason = s.reason;
        return result;
    }
    result.iterations = int(s.seeds.size());
    const Hypothesis* best = nullptr;
    for (const Hypothesis& h : s.hypotheses) {
        if (h.valid && (!best || h.inliers > best->inliers)) best = &h;
    }
    if (!best) {
        result.reason = "sc2pcr: no seed's consensus set fixes a transform";
        return result;
    }
    const double refine_tau =
        options.refine_threshold > 0 ? options.refine_threshold : options.inlier_threshold;
    result.T_tgt_src = refine(s.pts, best->T, refine_tau, options.refine_iterations);
    result.inlier_mask = correspondence::inlier_labels(c, result.T_tgt_src, options.inlier_threshold);
    result.num_inliers =
        std::size_t(std::count(result.inlier_mask.begin(), result.inlier_mask.end(), 1));
    result.valid = result.num_inliers >= 3;
    if (!result.valid) {
        result.reason = "sc2pcr: the best hypothesis has " + std::to_string(result.num_inliers) +
                        " inliers; at least 3 are needed";
    }
    return result;
}

}  // namespace gmf::estimators
