// SPDX-License-Identifier: MIT
// `--shard I/N` (core/shard.hpp): parsing, and N blocks that are the whole list in order.
#include "gmf/core/shard.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gmf/core/error.hpp"

namespace gmf {
namespace {

using ::testing::HasSubstr;

TEST(Shard, ParsesIOfN) {
    const Shard s = parse_shard("2/5");
    EXPECT_EQ(s.index, 2u);
    EXPECT_EQ(s.count, 5u);
    EXPECT_FALSE(s.whole());
    EXPECT_EQ(s.str(), "2/5");
    EXPECT_TRUE(parse_shard("0/1").whole());
    for (const char* bad : {"", "3", "/4", "1/", "a/4", "1/4x", "-1/4", "1/-4", "4/4", "0/0",
                            "1 /4"}) {
        try {
            parse_shard(bad);
            FAIL() << "no error for '" << bad << "'";
        } catch (const InvalidArgument& e) {
            EXPECT_THAT(e.what(), HasSubstr(std::string("--shard ") + bad + ":"));
        }
    }
}

TEST(Shard, BlocksAreTheWholeListInOrderAndNearEqual) {
    for (std::size_t n : {0u, 1u, 5u, 62u, 1000u}) {
        for (std::size_t count : {1u, 2u, 3u, 4u, 7u}) {
            std::size_t next = 0, smallest = n, largest = 0;
            for (std::size_t i = 0; i < count; ++i) {
                const auto [begin, end] = Shard{i, count}.block(n);
                EXPECT_EQ(begin, next) << n << " " << i << "/" << count;
                next = end;
                smallest = std::min(smallest, end - begin);
                largest = std::max(largest, end - begin);
            }
            EXPECT_EQ(next, n);
            EXPECT_LE(largest - smallest, 1u) << n << " in " << count;
        }
    }
    EXPECT_THROW((Shard{3, 3}.validate()), InvalidArgument);
    EXPECT_THROW((Shard{0, 0}.validate()), InvalidArgument);
}

}  // namespace
}  // namespace gmf
