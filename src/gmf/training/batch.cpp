// SPDX-License-Identifier: MIT
#include "gmf/training/batch.hpp"

#include <algorithm>
#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/correspondence/sampling.hpp"
#include "gmf/models/pixel_projection.hpp"

namespace gmf::training {

std::vector<std::size_t> sample_with_fill(std::size_t size, std::size_t n, Rng& rng) {
    if (size == 0) throw InvalidArgument("sample_with_fill: an empty correspondence set");
    std::vector<std::size_t> idx = correspondence::sample_indices(size, n, rng);
    while (idx.size() < n) idx.push_back(static_cast<std::size_t>(rng.index(size)));
    std::sort(idx.begin(), idx.end());
    return idx;
}

std::vector<std::size_t> sample_with_inlier_floor(const PairSample& pair, std::size_t n,
                                                  double min_inlier_ratio, double inlier_threshold,
                                                  Rng& rng) {
    if (!(min_inlier_ratio >= 0 && min_inlier_ratio < 1)) {
        throw InvalidArgument("sample_with_inlier_floor: min_inlier_ratio = " +
                              std::to_string(min_inlier_ratio) + ": must be in [0, 1)");
    }
    const Correspondences& c = pair.correspondences;
    if (min_inlier_ratio == 0) return sample_with_fill(c.size(), n, rng);
    const std::vector<std::uint8_t> labels =
        correspondence::inlier_labels(c, pair.T_gt, inlier_threshold);
    std::vector<std::size_t> inliers, outliers;
    for (std::size_t i = 0; i < c.size(); ++i) (labels[i] ? inliers : outliers).push_back(i);
    const auto want =
        static_cast<std::size_t>(std::ceil(min_inlier_ratio * static_cast<double>(n)));
    const bool natural = static_cast<double>(inliers.size()) >= min_inlier_ratio * c.size();
    if (inliers.empty() || outliers.empty() || natural) return sample_with_fill(c.size(), n, rng);
    const std::size_t k = std::min(want, inliers.size());
    std::vector<std::size_t> idx;
    idx.reserve(n);
    for (std::size_t i : correspondence::sample_indices(inliers.size(), k, rng)) {
        idx.push_back(inliers[i]);
    }
    for (std::size_t i : sample_with_fill(outliers.size(), n - k, rng)) idx.push_back(outliers[i]);
    std::sort(idx.begin(), idx.end());
    return idx;
}

torch::Tensor inlier_label_tensor(const Correspondences& c, const Eigen::Matrix4d& T_tgt_src,
                                  double inlier_threshold) {
    const auto n = static_cast<int64_t>(c.size());
    torch::Tensor labels = torch::empty({1, n}, torch::kFloat32);
    auto a = labels.accessor<float, 2>();
    const Eigen::Matrix3d R = T_tgt_src.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T_tgt_src.topRightCorner<3, 1>();
    for (int64_t i = 0; i < n; ++i) {
        const auto k = static_cast<size_t>(i);
        a[0][i] = (R * c.src[k] + t - c.tgt[k]).norm() < inlier_threshold ? 1.0f : 0.0f;
    }
    return labels;
}

TrainingBatch make_batch(const std::vector<const PairSample*>& pairs,
                         std::size_t num_correspondences, const AugmentOptions& augment,
                         double inlier_threshold, Rng& rng, const std::vector<PairCameras>* cameras,
                         double min_inlier_ratio) {
    if (pairs.empty()) throw InvalidArgument("make_batch: no pairs");
    if (cameras && cameras->size() != pairs.size()) {
        throw InvalidArgument("make_batch: " + std::to_string(cameras->size()) +
                              " camera pairs for " + std::to_string(pairs.size()) + " pairs");
    }
    if (num_correspondences < 3) {
        throw InvalidArgument("make_batch: num_correspondences = " +
                              std::to_string(num_correspondences) + ": must be >= 3");
    }
    const auto b = static_cast<int64_t>(pairs.size());
    const auto n = static_cast<int64_t>(num_correspondences);
    torch::Tensor src = torch::empty({b, n, 3}, torch::kFloat32);
    torch::Tensor tgt = torch::empty({b, n, 3}, torch::kFloat32);
    torch::Tensor T = torch::empty({b, 4, 4}, torch::kFloat32);
    std::vector<torch::Tensor> labels, src_pixels, tgt_pixels;
    std::vector<bool> swaps;
    auto s = src.accessor<float, 3>();
    auto q = tgt.accessor<float, 3>();
    auto Ta = T.accessor<float, 3>();
    for (int64_t k = 0; k < b; ++k) {
        const PairSample& pair = *pairs[static_cast<size_t>(k)];
        const auto idx = sample_with_inlier_floor(pair, num_correspondences, min_inlier_ratio,
                                                  inlier_threshold, rng);
        Correspondences c;
        c.reserve(idx.size());
        for (std::size_t i : idx) {
            c.src.push_back(pair.correspondences.src[i]);
            c.tgt.push_back(pair.correspondences.tgt[i]);
        }
        torch::Tensor ps, pt;
        if (cameras) {
            ps = models::project_to_grid(c.src, (*cameras)[static_cast<size_t>(k)].src);
            pt = models::project_to_grid(c.tgt, (*cameras)[static_cast<size_t>(k)].tgt);
        }
        Eigen::Matrix4d T_gt = pair.T_gt;
        bool swapped = false;
        augment_set(&c.src, &c.tgt, &T_gt, augment, rng, &swapped);
        if (cameras) {
            if (swapped) std::swap(ps, pt);
            src_pixels.push_back(ps);
            tgt_pixels.push_back(pt);
        }
        swaps.push_back(swapped);
        labels.push_back(inlier_label_tensor(c, T_gt, inlier_threshold));
        for (int64_t i = 0; i < n; ++i) {
            for (int d = 0; d < 3; ++d) {
                s[k][i][d] = static_cast<float>(c.src[static_cast<size_t>(i)][d]);
                q[k][i][d] = static_cast<float>(c.tgt[static_cast<size_t>(i)][d]);
            }
        }
        for (int r = 0; r < 4; ++r) {
            for (int col = 0; col < 4; ++col) Ta[k][r][col] = static_cast<float>(T_gt(r, col));
        }
    }
    TrainingBatch batch;
    batch.input = models::BackboneInput::from_points(src, tgt);
    if (cameras) {
        batch.input.src_pixels = torch::stack(src_pixels, 0);
        batch.input.tgt_pixels = torch::stack(tgt_pixels, 0);
    }
    batch.labels = torch::cat(labels, 0);
    batch.T_gt = T;
    batch.swapped = std::move(swaps);
    return batch;
}

std::size_t attach_hard_negatives(TrainingBatch* batch, const HardNegativeOptions& options) {
    const torch::Tensor src = batch->input.src.to(torch::kCPU).contiguous();
    const torch::Tensor tgt = batch->input.tgt.to(torch::kCPU).contiguous();
    const torch::Tensor T = batch->T_gt.to(torch::kCPU).contiguous();
    const int64_t b = src.size(0), n = src.size(1);
    torch::Tensor mask = torch::zeros({b, n}, torch::kFloat32);
    const auto s = src.accessor<float, 3>();
    const auto q = tgt.accessor<float, 3>();
    const auto Ta = T.accessor<float, 3>();
    auto m = mask.accessor<float, 2>();
    const auto y = batch->labels.to(torch::kCPU).contiguous();
    const auto ya = y.accessor<float, 2>();
    std::size_t sets = 0;
    for (int64_t k = 0; k < b; ++k) {
        Correspondences c;
        c.reserve(static_cast<std::size_t>(n));
        for (int64_t i = 0; i < n; ++i) {
            c.src.emplace_back(s[k][i][0], s[k][i][1], s[k][i][2]);
            c.tgt.emplace_back(q[k][i][0], q[k][i][1], q[k][i][2]);
        }
        Eigen::Matrix4d T_gt;
        for (int r = 0; r < 4; ++r)
            for (int col = 0; col < 4; ++col) T_gt(r, col) = Ta[k][r][col];
        const HardNegatives h = hard_negatives(c, T_gt, options);
        // The batch's labels were computed in double before the float copy; a row on τ's edge
        // that they call an inlier is never weighted as a negative.
        std::size_t marked = 0;
        for (int64_t i = 0; i < n; ++i) {
            const bool hard = h.mask[static_cast<std::size_t>(i)] && ya[k][i] == 0.0f;
            m[k][i] = hard ? 1.0f : 0.0f;
            marked += hard;
        }
        sets += marked > 0;
    }
    batch->hard_negatives = mask.to(batch->labels.device());
    return sets;
}

void attach_images(TrainingBatch* batch, const std::vector<const PairSample*>& pairs,
                   ImageCache& images, const data::ImagePerturbation& augment, Rng* rng,
                   ImageTokenCache* tokens) {
    const bool perturb = augment.kind != data::PerturbationKind::none;
    if (perturb && !rng) throw InvalidArgument("attach_images: an image augmentation needs an rng");
    if (batch->swapped.size() != pairs.size()) {
        throw InvalidArgument("attach_images: " + std::to_string(pairs.size()) +
                              " pairs for a batch of " + std::to_string(batch->swapped.size()));
    }
    std::vector<std::filesystem::path> src, tgt;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const PairSample& p = *pairs[k];
        require_views(p, "GMF needs cloud_bin_<k>.color.png beside each fragment");
        src.push_back(batch->swapped[k] ? p.tgt_image : p.src_image);
        tgt.push_back(batch->swapped[k] ? p.src_image : p.tgt_image);
    }
    const torch::Device device = batch->input.src.device();
    if (!perturb) {
        if (tokens) {
            batch->input.src_image_tokens = tokens->batch(src).to(device);
            batch->input.tgt_image_tokens = tokens->batch(tgt).to(device);
            return;
        }
        batch->input.src_image = images.batch(src).to(device);
        batch->input.tgt_image = images.batch(tgt).to(device);
        return;
    }
    // One view of each pair from the file, the other perturbed; as tokens, the file's come from
    // the cache and the perturbed one is encoded now.
    const auto view = [&](const std::filesystem::path& path) {
        return tokens ? tokens->get(path) : images.get(path);
    };
    const auto perturbed = [&](const std::filesystem::path& path) {
        torch::Tensor im = images.perturbed(path, augment, *rng);
        return tokens ? tokens->of_images(im.unsqueeze(0)).squeeze(0) : im;
    };
    std::vector<torch::Tensor> s, t;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const bool target = rng->uniform() < 0.5;
        s.push_back(target ? view(src[k]) : perturbed(src[k]));
        t.push_back(target ? perturbed(tgt[k]) : view(tgt[k]));
    }
    torch::Tensor& s_out = tokens ? batch->input.src_image_tokens : batch->input.src_image;
    torch::Tensor& t_out = tokens ? batch->input.tgt_image_tokens : batch->input.tgt_image;
    s_out = torch::stack(s, 0).to(device);
    t_out = torch::stack(t, 0).to(device);
}

}  // namespace gmf::training
