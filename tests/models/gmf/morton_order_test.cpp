// SPDX-License-Identifier: MIT
// LCPE over the Morton order of the source points (models/gmf/morton_order.hpp, issue 4 item 6a):
// the code's bit layout, the order and its inverse, the same output as index order when the set
// is already Morton-sorted, and permutation equivariance of GMF-PointDSC with it (index order
// lacks it: LCPE's neighbours are whatever the input order makes them).
#include <gtest/gtest.h>

#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/gmf/morton_order.hpp"
#include "models/small_backbone_config.hpp"

namespace gmf::models {
namespace {

TEST(MortonOrder, CodeInterleavesXYZ) {
    EXPECT_EQ(morton_code(1, 0, 0), 1u);
    EXPECT_EQ(morton_code(0, 1, 0), 2u);
    EXPECT_EQ(morton_code(0, 0, 1), 4u);
    EXPECT_EQ(morton_code(3, 0, 0), 9u);  // bits 0 and 3
    EXPECT_EQ(morton_code(0x1fffff, 0x1fffff, 0x1fffff), (1ULL << 63) - 1);
}

TEST(MortonOrder, OrderSortsTheCodesAndInverseUndoesIt) {
    torch::manual_seed(1);
    const torch::Tensor src = torch::rand({2, 50, 3});
    const MortonOrder m = morton_order(src, src);
    ASSERT_EQ(m.order.sizes(), (std::vector<int64_t>{2, 50}));
    const torch::Tensor x = torch::randn({2, 50, 4});
    EXPECT_TRUE(torch::equal(permute_tokens(permute_tokens(x, m.order), m.inverse), x));
    // Consecutive points in the order are closer than consecutive points in index order.
    const torch::Tensor sorted = permute_tokens(src, m.order);
    const auto step = [](const torch::Tensor& p) {
        return (p.narrow(1, 1, 49) - p.narrow(1, 0, 49)).norm(2, -1).mean().item<double>();
    };
    EXPECT_LT(step(sorted), 0.6 * step(src));
    // A second sort of the sorted set is the identity.
    const MortonOrder again = morton_order(sorted, permute_tokens(src, m.order));
    EXPECT_TRUE(torch::equal(again.order, torch::arange(50).repeat({2, 1})));
}

// GMF-PointDSC, 2 blocks, 16 channels, dense form, eval mode.
std::shared_ptr<Backbone> morton_model(LCPEOrder order) {
    BackboneConfig c = test::small_backbone_config(2, 16, true);
    c.gmf_lcpe_order = order;
    torch::manual_seed(11);
    auto net = make_backbone("pointdsc", c);
    net->module().eval();
    return net;
}

BackboneInput morton_input(const torch::Tensor& src, const torch::Tensor& tgt) {
    BackboneInput in = BackboneInput::from_points(src, tgt);
    torch::manual_seed(12);
    in.src_image = torch::rand({1, 3, 48, 64});
    in.tgt_image = torch::rand({1, 3, 48, 64});
    return in;
}

TEST(MortonOrder, EqualsIndexOrderOnAMortonSortedSet) {
    torch::manual_seed(2);
    const torch::Tensor src0 = torch::rand({1, 80, 3}) * 2;
    const torch::Tensor tgt0 = src0 + 0.05 * torch::randn({1, 80, 3});
    const MortonOrder m = morton_order(src0, tgt0);
    const BackboneInput in = morton_input(permute_tokens(src0, m.order), permute_tokens(tgt0, m.order));
    torch::NoGradGuard no_grad;
    const torch::Tensor a = morton_model(LCPEOrder::kIndex)->forward(in).logits;
    const torch::Tensor b = morton_model(LCPEOrder::kMorton)->forward(in).logits;
    EXPECT_TRUE(torch::equal(a, b));
}

TEST(MortonOrder, MakesGMFPermutationEquivariant) {
    torch::manual_seed(3);
    const torch::Tensor src = torch::rand({1, 80, 3}) * 2;
    const torch::Tensor tgt = src + 0.05 * torch::randn({1, 80, 3});
    const torch::Tensor perm = torch::randperm(80).view({1, 80});
    const BackboneInput in = morton_input(src, tgt);
    const BackboneInput pin = morton_input(permute_tokens(src, perm), permute_tokens(tgt, perm));
    torch::NoGradGuard no_grad;
    double err[2];
    int k = 0;
    for (const LCPEOrder order : {LCPEOrder::kMorton, LCPEOrder::kIndex}) {
        auto net = morton_model(order);
        const torch::Tensor a = net->forward(in).logits;        // [1, N]
        const torch::Tensor b = net->forward(pin).logits;       // permuted input
        const torch::Tensor a_perm = a.gather(1, perm);
        err[k++] = (b - a_perm).abs().max().item<double>() / a.abs().max().item<double>();
    }
    // Morton: equal up to the attention's summation order; index: LCPE sees other neighbours.
    EXPECT_LT(err[0], 1e-5);
    EXPECT_GT(err[1], 1e-3);
}

TEST(MortonOrder, NeedsGMFAndLCPE) {
    BackboneConfig c;
    c.gmf_lcpe_order = LCPEOrder::kMorton;
    EXPECT_THROW(c.validate(), InvalidArgument);
    c.gmf = true;
    c.gmf_lcpe = false;
    EXPECT_THROW(c.validate(), InvalidArgument);
    c.gmf_lcpe = true;
    EXPECT_NO_THROW(c.validate());
    // The names option files and checkpoints use; any other is no order.
    EXPECT_EQ(lcpe_order_from_name("morton"), LCPEOrder::kMorton);
    EXPECT_EQ(lcpe_order_from_name("index"), LCPEOrder::kIndex);
    EXPECT_EQ(name_of(LCPEOrder::kMorton), "morton");
    EXPECT_FALSE(lcpe_order_from_name("hilbert"));
}

}  // namespace
}  // namespace gmf::models
