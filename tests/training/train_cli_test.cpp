// SPDX-License-Identifier: MIT
// `gmf train` end to end on a two-scene fragment dataset, and its errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "test_data.hpp"
#include "training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct TrainCliRun {
    int code = -1;
    std::string out;  // stdout + stderr
};

TrainCliRun train_cli_run(const std::string& args) {
    TrainCliRun r;
    const std::string cmd = test::gmf_binary() + " train " + args + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return r;
    std::array<char, 4096> buf{};
    while (fgets(buf.data(), buf.size(), pipe)) r.out += buf.data();
    const int status = pclose(pipe);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

TEST(TrainCli, TrainsWritesTheRunAndReportsBadInput) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    const std::string common = " --dataset " + (dir / "data").string() +
                               " --layers 1 --channels 8 --batch-size 1 --correspondences 64 "
                               "--val-correspondences 64 --threads 1 --quiet";
    const TrainCliRun ok = train_cli_run("--model pointcn --out " + (dir / "run").string() +
                                         common + " --epochs 2");
    ASSERT_EQ(ok.code, 0) << ok.out;
    const auto j = nlohmann::json::parse(ok.out);
    EXPECT_EQ(j["model"], "pointcn");
    EXPECT_EQ(j["epochs"], 2);
    EXPECT_EQ(j["train_pairs"], 1);
    EXPECT_EQ(j["val_pairs"], 1);
    for (const char* f : {"best.pt", "last.pt", "log.csv", "log.json"}) {
        EXPECT_TRUE(fs::exists(dir / "run" / f)) << f;
    }
    // Bad input is one line on stderr and exit code 2 (the library cases: trainer_test.cpp).
    const TrainCliRun data = train_cli_run("--model pointcn --out " + (dir / "r2").string() +
                                           " --dataset " + (dir / "missing").string());
    EXPECT_EQ(data.code, 2);
    EXPECT_THAT(data.out, HasSubstr("gmf: error:"));
    EXPECT_THAT(data.out, HasSubstr("missing: no such dataset folder"));
}

}  // namespace
}  // namespace gmf::training
