// SPDX-License-Identifier: MIT
// Data-parallel steps over c10d/Gloo on localhost, the ranks as threads of this process: two ranks
// on half the batch each take the steps one process takes on all of it, and a rank that is
// missing or gone ends the others' calls with an IoError, never a hang.
#include "gmf/training/data_parallel.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>
#include <vector>

#include "gmf/core/error.hpp"

namespace gmf::training {
namespace {

using ::testing::HasSubstr;

// A port per test and process, so parallel ctest runs do not meet.
int test_port(int offset) { return 20000 + int(::getpid() % 20000) + offset * 7919 % 5000; }

torch::nn::Sequential tiny_net(uint64_t seed) {
    torch::manual_seed(seed);
    return torch::nn::Sequential(torch::nn::Linear(4, 3), torch::nn::Tanh(),
                                 torch::nn::Linear(3, 1));
}

// `steps` SGD steps of the mean squared error on rows [begin, end) of (x, y), gradients averaged
// over the ranks by `dp` (nullptr: one process).
void train_steps(torch::nn::Sequential& net, const torch::Tensor& x, const torch::Tensor& y,
                 int64_t begin, int64_t end, int steps, DataParallel* dp) {
    torch::optim::SGD sgd(net->parameters(), torch::optim::SGDOptions(0.1));
    for (int s = 0; s < steps; ++s) {
        sgd.zero_grad();
        const torch::Tensor loss =
            torch::mse_loss(net->forward(x.slice(0, begin, end)), y.slice(0, begin, end));
        loss.backward();
        if (dp) dp->average_gradients(*net);
        sgd.step();
    }
}

double max_difference(torch::nn::Sequential& a, torch::nn::Sequential& b) {
    double worst = 0;
    const auto pa = a->parameters(), pb = b->parameters();
    for (size_t i = 0; i < pa.size(); ++i) {
        worst = std::max(worst, (pa[i] - pb[i]).abs().max().item<double>());
    }
    return worst;
}

TEST(DataParallel, TwoRanksOnHalfTheBatchTakeTheOneProcessSteps) {
    torch::manual_seed(7);
    const torch::Tensor x = torch::randn({8, 4});
    const torch::Tensor y = torch::randn({8, 1});
    auto single = tiny_net(1);
    train_steps(single, x, y, 0, 8, 5, nullptr);

    // Rank 1 starts from other weights: the broadcast must replace them with rank 0's.
    std::vector<torch::nn::Sequential> nets = {tiny_net(1), tiny_net(2)};
    ASSERT_GT(max_difference(nets[0], nets[1]), 0.01);
    std::vector<double> losses(2);
    std::vector<std::string> errors(2);
    const int port = test_port(0);
    const auto rank = [&](int r) {
        try {
            DataParallelOptions o;
            o.rank = r;
            o.world_size = 2;
            o.master_port = port;
            o.timeout = std::chrono::seconds(30);
            DataParallel dp(o);
            dp.broadcast(*nets[r]);
            train_steps(nets[r], x, y, 4 * r, 4 * r + 4, 5, &dp);
            losses[r] = dp.mean(r == 0 ? 1.0 : 3.0);
        } catch (const std::exception& e) {
            errors[r] = e.what();
        }
    };
    std::thread r0(rank, 0), r1(rank, 1);
    r0.join();
    r1.join();
    ASSERT_EQ(errors[0], "");
    ASSERT_EQ(errors[1], "");
    EXPECT_EQ(max_difference(nets[0], nets[1]), 0.0);  // one all-reduce result for both
    EXPECT_LT(max_difference(nets[0], single), 1e-6);   // the same steps up to float rounding
    EXPECT_EQ(losses[0], 2.0);
    EXPECT_EQ(losses[1], 2.0);
}

TEST(DataParallel, AMissingRankIsAnErrorWithinTheTimeout) {
    DataParallelOptions o;
    o.rank = 0;
    o.world_size = 2;
    o.master_port = test_port(1);
    o.timeout = std::chrono::milliseconds(500);
    const auto t0 = std::chrono::steady_clock::now();
    try {
        DataParallel dp(o);
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("data-parallel rank 0 of 2: no rendezvous at 127.0.0.1:" +
                                        std::to_string(o.master_port)));
    }
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
}

TEST(DataParallel, ARankThatLeavesEndsTheOthersCall) {
    auto net = tiny_net(3);
    std::string error;
    const int port = test_port(2);
    std::thread leaver([&] {
        DataParallelOptions o;
        o.rank = 1;
        o.world_size = 2;
        o.master_port = port;
        o.timeout = std::chrono::seconds(30);
        auto own = tiny_net(4);
        DataParallel dp(o);
        dp.broadcast(*own);
    });  // its group closes here, before any gradient all-reduce
    try {
        DataParallelOptions o;
        o.world_size = 2;
        o.master_port = port;
        o.timeout = std::chrono::seconds(3);
        DataParallel dp(o);
        dp.broadcast(*net);
        leaver.join();
        net->forward(torch::randn({2, 4})).sum().backward();
        dp.average_gradients(*net);
        error = "no error";
    } catch (const IoError& e) {
        error = e.what();
    }
    if (leaver.joinable()) leaver.join();
    EXPECT_THAT(error, HasSubstr("data-parallel rank 0 of 2: gradient all-reduce failed"));
}

TEST(DataParallel, OneProcessIsANoOpAndTheOptionsAreChecked) {
    auto net = tiny_net(5);
    net->forward(torch::randn({2, 4})).sum().backward();
    const torch::Tensor g = net->parameters()[0].grad().clone();
    DataParallel dp{DataParallelOptions{}};
    dp.broadcast(*net);
    dp.average_gradients(*net);
    EXPECT_TRUE(net->parameters()[0].grad().equal(g));
    EXPECT_EQ(dp.mean(2.5), 2.5);
    EXPECT_TRUE(dp.is_main());

    DataParallelOptions bad;
    bad.world_size = 2;
    bad.rank = 2;
    EXPECT_THAT([&] { bad.validate(); },
                ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("DataParallelOptions.rank = 2")));

    ::setenv("RANK", "1", 1);
    ::setenv("WORLD_SIZE", "4", 1);
    ::setenv("MASTER_ADDR", "node0", 1);
    ::setenv("MASTER_PORT", "12345", 1);
    const DataParallelOptions env = DataParallelOptions::from_environment();
    EXPECT_EQ(env.rank, 1);
    EXPECT_EQ(env.world_size, 4);
    EXPECT_EQ(env.master_addr, "node0");
    EXPECT_EQ(env.master_port, 12345);
    ::setenv("WORLD_SIZE", "four", 1);
    EXPECT_THAT([] { DataParallelOptions::from_environment(); },
                ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("WORLD_SIZE='four'")));
    for (const char* v : {"RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT"}) ::unsetenv(v);
    EXPECT_EQ(DataParallelOptions::from_environment().world_size, 1);
}

}  // namespace
}  // namespace gmf::training
