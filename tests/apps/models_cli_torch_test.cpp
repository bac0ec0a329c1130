// SPDX-License-Identifier: MIT
// `gmf models export` and the shipped models as defaults: a trained checkpoint exported to
// float16, found through GMF_MODELS_DIR by `gmf models` and by `gmf register --method pointdsc`
// without --weights (same transform as with --weights), and a clear error when none ships.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "gmf/training/checkpoint.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Sets an environment variable for the scope of a test (the gmf child process inherits it).
struct ModelsCliEnv {
    ModelsCliEnv(const char* name, const std::string& value) : name_(name) {
        setenv(name, value.c_str(), 1);
    }
    ~ModelsCliEnv() { unsetenv(name_); }
    const char* name_;
};

TEST(ModelsCli, ExportedModelIsTheDefaultOfItsMethod) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    const test::CliRun t = test::run_gmf(
        "train", "--model pointdsc --dataset " + (dir / "data").string() + " --out " +
                     (dir / "run").string() +
                     " --layers 2 --channels 16 --batch-size 1 --correspondences 64 "
                     "--val-correspondences 64 --threads 1 --quiet --epochs 1");
    ASSERT_EQ(t.code, 0) << t.out;
    fs::create_directories(dir / "models");
    const test::CliRun e = test::run_gmf(
        "models", "export " + (dir / "run" / "best.pt").string() + " " +
                      (dir / "models" / "pointdsc.pt").string());
    ASSERT_EQ(e.code, 0) << e.out;
    EXPECT_THAT(e.out, HasSubstr("float16"));
    EXPECT_LT(fs::file_size(dir / "models" / "pointdsc.pt"), fs::file_size(dir / "run" / "best.pt"));

    const ModelsCliEnv env("GMF_MODELS_DIR", (dir / "models").string());
    const test::CliRun list = test::run_gmf("models", "");
    ASSERT_EQ(list.code, 0) << list.out;
    EXPECT_THAT(list.out, HasSubstr("| pointdsc | off | pointdsc.pt |"));
    EXPECT_THAT(list.out, HasSubstr("float16"));
    // Each shipped model's weights hash, the one read_checkpoint verifies (issue 21 item 5).
    const std::string hash =
        read_checkpoint(dir / "models" / "pointdsc.pt").meta.at(kWeightsHashKey).get<std::string>();
    EXPECT_EQ(hash.size(), 64u);
    EXPECT_THAT(list.out, HasSubstr("| " + hash + " |"));

    const fs::path frag = dir / "data" / "train" / "fragments" / "tiny-0";
    const std::string clouds = (frag / "cloud_bin_1.ply").string() + " " + (frag / "cloud_bin_0.ply").string();
    const test::RegisterRun shipped = test::run_register(clouds + " --method pointdsc");
    ASSERT_EQ(shipped.code == 0 || shipped.code == 1, true) << shipped.out;
    const test::RegisterRun explicit_weights = test::run_register(
        clouds + " --method pointdsc --weights " + (dir / "models" / "pointdsc.pt").string());
    const auto transform = [](const std::string& json) {
        return nlohmann::json::parse(json)["transform"];
    };
    EXPECT_EQ(transform(shipped.json), transform(explicit_weights.json));
    // The JSON names the shipped file it took.
    EXPECT_EQ(nlohmann::json::parse(shipped.json)["weights"],
              (dir / "models" / "pointdsc.pt").string());

    // No GMF model ships in this folder: the error says so and how to give weights.
    const test::CliRun gmf = test::run_gmf("register", clouds + " --method pointdsc --gmf on");
    EXPECT_EQ(gmf.code, 2);
    EXPECT_THAT(gmf.out, HasSubstr("no model of this kind ships with gmf"));
    EXPECT_THAT(gmf.out, HasSubstr("--weights"));
    // --no-safeguard is DGR's only.
    const test::CliRun sg = test::run_gmf("register", clouds + " --method pointdsc --no-safeguard");
    EXPECT_EQ(sg.code, 2);
    EXPECT_THAT(sg.out, HasSubstr("only dgr"));
    // --regnet-solver is 3dregnet's only, and a classical method takes neither flag.
    const test::CliRun rs =
        test::run_gmf("register", clouds + " --method pointdsc --regnet-solver svd");
    EXPECT_EQ(rs.code, 2);
    EXPECT_THAT(rs.out, HasSubstr("only 3dregnet"));
    const test::CliRun classical =
        test::run_gmf("register", clouds + " --method ransac --no-safeguard");
    EXPECT_EQ(classical.code, 2);
    EXPECT_THAT(classical.out, HasSubstr("is classical"));

    // Coordinates beyond float32 given to a learned method: one line naming the file and why
    // (issue 21 item 4), where it used to be "BackboneInput.src: contains NaN or Inf".
    {
        std::ofstream corr(dir / "huge.txt");
        for (int i = 0; i < 20; ++i) corr << i << " " << i % 3 << " " << i % 5 << " 0 1 2\n";
        corr << "1e300 0 0 1 2 3\n";
    }
    const test::CliRun huge = test::run_gmf(
        "register", clouds + " --method pointdsc --corr " + (dir / "huge.txt").string());
    EXPECT_EQ(huge.code, 2) << huge.out;
    EXPECT_THAT(huge.out, HasSubstr((dir / "huge.txt").string() + ": "));
    EXPECT_THAT(huge.out, HasSubstr("correspondence 20 has a coordinate of 1e+300"));
    EXPECT_THAT(huge.out, HasSubstr("float32"));
}

// A model that reads each correspondence's pixel ([xyz rgb] concatenation) trains and validates
// with each pair's cameras, and `gmf register` takes them from --src/--tgt-intrinsics.
TEST(ModelsCli, RegisterGivesPixelModelsTheirCameras) {
    const fs::path dir = test::scratch_dir();
    const fs::path data = dir / "data";
    fixtures::write_fragment_dataset(data, {"train", "val"});
    fixtures::write_fragment_views(data, {"train", "val"});
    fixtures::write_fragment_intrinsics(data, {"train", "val"});
    const test::CliRun t = test::run_gmf(
        "train", "--model pointcn --texture-concat rgb --dataset " + data.string() + " --out " +
                     (dir / "run").string() +
                     " --layers 1 --channels 8 --batch-size 1 --correspondences 64 "
                     "--val-correspondences 64 --threads 1 --quiet --epochs 1");
    ASSERT_EQ(t.code, 0) << t.out;
    const fs::path frag = data / "train" / "fragments" / "tiny-0";
    const std::string args = (frag / "cloud_bin_1.ply").string() + " " +
                             (frag / "cloud_bin_0.ply").string() + " --method pointcn --weights " +
                             (dir / "run" / "best.pt").string() + " --src-image " +
                             (frag / "cloud_bin_1.color.png").string() + " --tgt-image " +
                             (frag / "cloud_bin_0.color.png").string();
    const test::CliRun without = test::run_gmf("register", args);
    EXPECT_EQ(without.code, 2);
    EXPECT_THAT(without.out, HasSubstr("has no camera"));
    const std::string intr = (frag / "camera-intrinsics.txt").string();
    const test::RegisterRun with =
        test::run_register(args + " --src-intrinsics " + intr + " --tgt-intrinsics " + intr);
    EXPECT_TRUE(with.code == 0 || with.code == 1) << with.out;
    EXPECT_THAT(with.json, HasSubstr("\"transform\""));
    const test::CliRun no_image = test::run_gmf(
        "register", (frag / "cloud_bin_1.ply").string() + " " + (frag / "cloud_bin_0.ply").string() +
                        " --src-intrinsics " + intr);
    EXPECT_EQ(no_image.code, 2);
    EXPECT_THAT(no_image.out, HasSubstr("needs --src-image"));
}

}  // namespace
}  // namespace gmf::training
