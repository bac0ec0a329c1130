// SPDX-License-Identifier: MIT
// The torch test binary's environment: LibTorch defaults to 1 intra-op thread on the target VMs
// (docs/toolchain.md §1), so every torch test runs on 2 threads unless GMF_NUM_THREADS says else.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <string>

namespace {

int wanted_threads() {
    if (const char* env = std::getenv("GMF_NUM_THREADS")) {
        const int n = std::atoi(env);
        if (n > 0) return n;
    }
    return 2;
}

class TorchThreads : public ::testing::Environment {
   public:
    void SetUp() override { at::set_num_threads(wanted_threads()); }
};

[[maybe_unused]] ::testing::Environment* const kTorchThreads =
    ::testing::AddGlobalTestEnvironment(new TorchThreads);

TEST(TorchEnvironment, RunsOnTheRequestedThreadCount) {
    EXPECT_EQ(at::get_num_threads(), wanted_threads());
}

}  // namespace
