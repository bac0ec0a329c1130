// SPDX-License-Identifier: MIT
#include "gmf/core/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>

TEST(Rng, SameSeedSameStream) {
    gmf::Rng a(42), b(42), c(43);
    for (int i = 0; i < 100; ++i) {
        const auto x = a.next_u64();
        EXPECT_EQ(x, b.next_u64());
        EXPECT_NE(x, c.next_u64());
    }
}

TEST(Rng, MomentsOfUniformAndNormal) {
    gmf::Rng r(7);
    double su = 0, sn = 0, sn2 = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        su += r.uniform();
        const double z = r.normal();
        sn += z;
        sn2 += z * z;
    }
    EXPECT_NEAR(su / n, 0.5, 0.005);
    EXPECT_NEAR(sn / n, 0.0, 0.01);
    EXPECT_NEAR(sn2 / n, 1.0, 0.01);
}

TEST(Rng, IndexIsUniformAndInRange) {
    gmf::Rng r(3);
    int counts[7] = {};
    for (int i = 0; i < 70000; ++i) {
        const auto k = r.index(7);
        ASSERT_LT(k, 7u);
        ++counts[k];
    }
    for (int c : counts) EXPECT_NEAR(c, 10000, 400);
}

TEST(Rng, ForksAreIndependentAndReproducible) {
    gmf::Rng base(1);
    auto f1 = base.fork(1), f1b = base.fork(1), f2 = base.fork(2);
    const auto x = f1.next_u64();
    EXPECT_EQ(x, f1b.next_u64());
    EXPECT_NE(x, f2.next_u64());
}
