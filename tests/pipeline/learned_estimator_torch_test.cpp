// SPDX-License-Identifier: MIT
#include "gmf/pipeline/learned_estimator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/training/trainer.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::pipeline {
namespace {

using namespace gmf::training;

using ::testing::HasSubstr;

TEST(LearnedEstimator, ATrainedCheckpointRegistersCorrespondences) {
    const auto dir = test::scratch_dir();
    const auto train = fixtures::synthetic_pairs(8, 96, 0.5, 21);
    TrainOptions o = fixtures::tiny_options("pointcn", dir);
    o.epochs = 3;
    const TrainResult r = train_on(o, train, fixtures::synthetic_pairs(2, 96, 0.5, 22));

    LearnedEstimatorOptions eo;
    eo.model = "pointcn";
    eo.weights = r.best;
    eo.threads = 1;
    const CorrespondenceEstimator estimate = make_learned_estimator(eo);
    const auto test_pairs = fixtures::synthetic_pairs(3, 200, 0.5, 23);
    for (const auto& p : test_pairs) {
        const estimators::RegistrationResult res = estimate(p.correspondences);
        ASSERT_EQ(res.inlier_mask.size(), p.correspondences.size());
        if (!res.valid) {
            EXPECT_FALSE(res.reason.empty());
            continue;
        }
        const Eigen::Matrix3d R = res.T_tgt_src.topLeftCorner<3, 3>();
        EXPECT_NEAR(R.determinant(), 1.0, 1e-5);
        std::size_t n = 0;
        for (auto m : res.inlier_mask) n += m;
        EXPECT_EQ(n, res.num_inliers);
    }
    // Too few correspondences: no transform, with the reason; not an exception.
    Correspondences two;
    two.src = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
    two.tgt = two.src;
    const auto small = estimate(two);
    EXPECT_FALSE(small.valid);
    EXPECT_THAT(small.reason, HasSubstr("needs 3"));
}

// 3dregnet's two solvers: "regression" returns its regression head's pose, "svd" the weighted
// Procrustes of its classifier's relu(tanh(logit)) weights, recomputed here with Eigen alone.
TEST(LearnedEstimator, RegNet3DSolverChoosesRegressionOrWeightedSVD) {
    const auto dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("3dregnet", dir);
    o.epochs = 2;
    const TrainResult r = train_on(o, fixtures::synthetic_pairs(8, 96, 0.5, 31),
                                   fixtures::synthetic_pairs(2, 96, 0.5, 32));
    LearnedEstimatorOptions eo;
    eo.model = "3dregnet";
    eo.weights = r.best;
    eo.threads = 1;
    eo.safeguard = false;  // the solvers' own answers
    const auto regression = make_learned_estimator(eo);
    eo.backbone.inference.regnet3d_solver = models::RegNet3DSolver::kWeightedSVD;
    const auto svd = make_learned_estimator(eo);
    const Correspondences c = fixtures::synthetic_pairs(1, 200, 0.5, 33)[0].correspondences;

    // The network's logits and regressed pose, straight from the module.
    const auto backbone = load_backbone("3dregnet", r.best);
    backbone->module().eval();
    torch::NoGradGuard no_grad;
    const auto out = backbone->forward(models::BackboneInput::from_correspondences(c, torch::kCPU));
    const torch::Tensor w = models::inlier_weights(out.logits)[0].to(torch::kFloat64).contiguous();
    const double* wp = w.data_ptr<double>();
    double sum = 0;
    Eigen::Vector3d mp = Eigen::Vector3d::Zero(), mq = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < c.size(); ++i) {
        sum += wp[i];
        mp += wp[i] * c.src[i];
        mq += wp[i] * c.tgt[i];
    }
    ASSERT_GT(sum, 0.0) << "the tiny model gives no correspondence a positive weight";
    mp /= sum;
    mq /= sum;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < c.size(); ++i) {
        H += wp[i] * (c.src[i] - mp) * (c.tgt[i] - mq).transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> s(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (s.matrixV() * s.matrixU().transpose()).determinant() < 0 ? -1 : 1;
    const Eigen::Matrix3d R = s.matrixV() * D * s.matrixU().transpose();
    const Eigen::Vector3d t = mq - R * mp;

    const estimators::RegistrationResult rs = svd(c);
    ASSERT_TRUE(rs.valid) << rs.reason;
    EXPECT_LT((rs.T_tgt_src.topLeftCorner<3, 3>() - R).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT((rs.T_tgt_src.topRightCorner<3, 1>() - t).cwiseAbs().maxCoeff(), 1e-4);

    const torch::Tensor Tr = out.T_regressed[0].to(torch::kFloat64).contiguous();
    const estimators::RegistrationResult rr = regression(c);
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            EXPECT_NEAR(rr.T_tgt_src(i, j), Tr[i][j].item<double>(), 1e-5) << i << "," << j;
        }
    }
    EXPECT_GT((rr.T_tgt_src - rs.T_tgt_src).cwiseAbs().maxCoeff(), 1e-3);

    // The solver is kept by the estimator, not read back from the checkpoint: the regression
    // estimator made first still gives the regressed pose.
    EXPECT_EQ(regression(c).T_tgt_src, rr.T_tgt_src);
}

TEST(LearnedEstimator, BadOptionsAreClearErrors) {
    const auto dir = test::scratch_dir();
    LearnedEstimatorOptions eo;
    eo.model = "pointcn";
    try {
        make_learned_estimator(eo);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("needs --weights"));
    }
    eo.weights = dir / "absent.pt";
    EXPECT_THROW(make_learned_estimator(eo), IoError);
    // A CUDA device with a LibTorch that has none (Debian's): one line, before any weights are
    // read, where LibTorch's own error is a stack trace.
    if (!torch::cuda::is_available()) {
        eo.device = "cuda:0";
        try {
            make_learned_estimator(eo);
            FAIL() << "no error";
        } catch (const InvalidArgument& e) {
            EXPECT_THAT(e.what(), HasSubstr("device 'cuda:0': no CUDA here"));
            EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
        }
        eo.device = "cpu";
    }
    eo.model = "ransac";
    try {
        make_learned_estimator(eo);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("unknown backbone 'ransac'"));
    }
    const auto names = learned_method_names();
    EXPECT_THAT(names, ::testing::IsSupersetOf({"pointdsc", "pointcn", "3dregnet"}));
}

// The real FPFH correspondences of redkitchen 24-59 (5,678, 3.7% inliers) and their ground truth.
struct SgRealSet {
    Correspondences c;
    Eigen::Matrix4d T_gt;
};
SgRealSet sg_real_set(const std::filesystem::path& dir) {
    SgRealSet s;
    s.c = io::read_correspondences(dir / "corr_data.txt");
    std::ifstream in(dir / "GTmat.txt");
    for (int r = 0; r < 4; ++r) {
        for (int k = 0; k < 4; ++k) in >> s.T_gt(r, k);
    }
    return s;
}

bool sg_registered(const estimators::RegistrationResult& r, const Eigen::Matrix4d& T_gt) {
    const Eigen::Matrix3d dR = r.T_tgt_src.topLeftCorner<3, 3>().transpose() *
                               T_gt.topLeftCorner<3, 3>();
    const double re = std::acos(std::clamp((dR.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI;
    const double te = (r.T_tgt_src.topRightCorner<3, 1>() - T_gt.topRightCorner<3, 1>()).norm();
    return r.valid && re < 15.0 && te < 0.30;
}

std::filesystem::path sg_shipped(const std::string& file) {
    return std::filesystem::path(GMF_SOURCE_DIR) / "models" / file;
}

// A barely trained pointcn (2 epochs of 3 steps on toy sets) is a wrong model on real FPFH
// correspondences at 3.7% inliers: its pure form does not register the pair; the safeguard (the
// library's default) does, through RANSAC, and says so.
TEST(LearnedEstimator, SafeguardReplacesAWrongLearnedAnswerByRansac) {
    const auto real = test::real_data("3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59");
    GMF_REQUIRE_DATA(real);
    const SgRealSet set = sg_real_set(real);
    const auto dir = test::scratch_dir();
    const TrainResult r = train_on(fixtures::tiny_options("pointcn", dir),
                                   fixtures::synthetic_pairs(8, 96, 0.5, 41),
                                   fixtures::synthetic_pairs(2, 96, 0.5, 42));
    LearnedEstimatorOptions eo;
    eo.model = "pointcn";
    eo.weights = r.best;
    eo.threads = 1;
    EXPECT_TRUE(eo.safeguard_on());
    const auto guarded_estimator = make_learned_estimator(eo);
    eo.safeguard = false;
    const estimators::RegistrationResult pure = make_learned_estimator(eo)(set.c);
    EXPECT_FALSE(sg_registered(pure, set.T_gt));
    EXPECT_EQ(pure.selected, "");
    const estimators::RegistrationResult guarded = guarded_estimator(set.c);
    ASSERT_TRUE(guarded.valid) << guarded.reason;
    EXPECT_EQ(guarded.selected, "ransac");
    EXPECT_TRUE(sg_registered(guarded, set.T_gt));
    EXPECT_GT(guarded.num_inliers, 150u);
    // Seeded: the same answer twice.
    EXPECT_EQ(guarded_estimator(set.c).T_tgt_src, guarded.T_tgt_src);
}

// The shipped PointDSC on the real pair 0/6 (half ground-truth inliers): it registers the pair in
// both forms; with the safeguard the answer is the better-supported hypothesis, and it is right.
TEST(LearnedEstimator, SafeguardKeepsARightAnswerRight) {
    GMF_REQUIRE_DATA(test::real_pair06_dir());
    GMF_REQUIRE_DATA(test::real_pair06_frames());
    const auto pair = test::load_real_pair06();
    const Correspondences c = test::real_pair06_correspondences(pair, 40);
    LearnedEstimatorOptions eo;
    eo.model = "pointdsc";
    eo.weights = sg_shipped("pointdsc.pt");
    eo.threads = 1;
    const estimators::RegistrationResult guarded = make_learned_estimator(eo)(c);
    eo.safeguard = false;
    const estimators::RegistrationResult pure = make_learned_estimator(eo)(c);
    EXPECT_TRUE(sg_registered(pure, pair.T_tgt_src)) << pure.reason;
    EXPECT_TRUE(sg_registered(guarded, pair.T_tgt_src)) << guarded.reason;
    EXPECT_TRUE(guarded.selected == "learned" || guarded.selected == "ransac" ||
                guarded.selected == "sc2pcr")
        << guarded.selected;
    // Never less support than the pure answer at τ: the pure answer, refit (which never loses
    // support), was a candidate. (PointDSC's own mask is its seed's labels, not this count.)
    const auto pure_at_tau = correspondence::inlier_labels(c, pure.T_tgt_src, 0.10);
    EXPECT_GE(guarded.num_inliers,
              std::size_t(std::count(pure_at_tau.begin(), pure_at_tau.end(), 1)));
}

// The selection's default: on, except for the paper's plain DGR (dgr without its own safeguard).
TEST(LearnedEstimator, SelectionDefaults) {
    LearnedEstimatorOptions o;
    o.model = "pointdsc";
    EXPECT_TRUE(o.safeguard_on());
    o.model = "dgr";
    EXPECT_TRUE(o.safeguard_on());
    o.backbone.inference.dgr_safeguard = false;
    EXPECT_FALSE(o.safeguard_on());
    o.safeguard = true;
    EXPECT_TRUE(o.safeguard_on());
    o.model = "pointcn";
    o.safeguard = false;
    EXPECT_FALSE(o.safeguard_on());
    o.safeguard_ransac.uniform_fraction = 2.0;
    o.weights = "x.pt";
    try {
        o.validate();
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("safeguard_ransac: RANSACOptions.uniform_fraction"));
    }
}

// Issue 21 item 3: 1000 copies of one row and collinear rows gave "valid" transforms from the
// learned solvers; now both forms say the rotation is undetermined.
TEST(LearnedEstimator, DegenerateSelectionsAreInvalidInBothForms) {
    Correspondences copies;
    copies.src.assign(1000, Eigen::Vector3d(0.4, -1.2, 2.5));
    copies.tgt.assign(1000, Eigen::Vector3d(1.0, 0.3, 2.0));
    Correspondences line;
    for (int i = 0; i < 200; ++i) {
        line.src.push_back({0.01 * i, 0.0, 1.0});
        line.tgt.push_back({0.01 * i, 0.0, 1.01});
    }
    for (const std::string model : {"pointdsc", "pointcn"}) {
        for (const bool safeguard : {false, true}) {
            LearnedEstimatorOptions eo;
            eo.model = model;
            eo.weights = sg_shipped(model + ".pt");
            eo.threads = 1;
            eo.safeguard = safeguard;
            const auto estimate = make_learned_estimator(eo);
            for (const Correspondences* c : {&copies, &line}) {
                const estimators::RegistrationResult r = estimate(*c);
                EXPECT_FALSE(r.valid) << model << (safeguard ? " safeguard" : " pure");
                EXPECT_THAT(r.reason, HasSubstr(c == &copies ? "coincide" : "collinear"))
                    << model;
                EXPECT_EQ(r.selected, safeguard ? "none" : "");
            }
        }
    }
}

// `gmf register`: the safeguard by default for a learned method, stated in the JSON with the
// winner; --selection pure is the paper's form; a classical method takes no --selection; DGR's
// --no-safeguard is unchanged.
TEST(LearnedEstimator, RegisterStatesTheSelection) {
    GMF_REQUIRE_DATA(test::real_pair06_dir());
    GMF_REQUIRE_DATA(test::real_pair06_frames());
    const auto pair = test::load_real_pair06();
    const Correspondences c = test::real_pair06_correspondences(pair, 80);
    const auto dir = test::scratch_dir();
    const auto corr = dir / "corr.txt";
    {
        std::ofstream out(corr);
        out.precision(17);
        for (std::size_t i = 0; i < c.size(); ++i) {
            out << c.src[i].x() << " " << c.src[i].y() << " " << c.src[i].z() << " "
                << c.tgt[i].x() << " " << c.tgt[i].y() << " " << c.tgt[i].z() << "\n";
        }
    }
    const std::string clouds = (test::real_pair06_dir() / "cloud_bin_6.ply").string() + " " +
                               (test::real_pair06_dir() / "cloud_bin_0.ply").string() +
                               " --corr " + corr.string() + " --method pointdsc";
    const auto json = [](const test::RegisterRun& run) { return nlohmann::json::parse(run.json); };
    const auto scored = dir / "scored.txt";
    const test::RegisterRun guarded =
        test::run_register(clouds + " --out-corr " + scored.string());
    ASSERT_EQ(guarded.code, 0) << guarded.out;
    const auto g = json(guarded);
    // --out-corr: every correspondence with its inlier flag and the model's probability.
    {
        std::ifstream in(scored);
        std::string line;
        std::getline(in, line);
        EXPECT_EQ(line.rfind("# xs ys zs", 0), 0u) << line;
        std::size_t rows = 0, flagged = 0, fractional = 0;
        double low = 1, high = 0;
        while (std::getline(in, line)) {
            std::istringstream fields(line);
            std::vector<double> v{std::istream_iterator<double>(fields), {}};
            ASSERT_EQ(v.size(), 10u) << line;
            flagged += v[8] == 1.0;
            fractional += v[9] > 1e-3 && v[9] < 1 - 1e-3;
            low = std::min(low, v[9]);
            high = std::max(high, v[9]);
            ++rows;
        }
        EXPECT_EQ(rows, c.size());
        EXPECT_EQ(flagged, g["num_inliers"].get<std::size_t>());
        // Probabilities, not 0/1 flags, and not one value for all.
        EXPECT_GE(low, 0.0);
        EXPECT_LE(high, 1.0);
        EXPECT_GT(fractional, rows / 2);
        EXPECT_GT(high - low, 0.1) << low << " .. " << high;
    }
    EXPECT_EQ(g["safeguard"], true);
    EXPECT_TRUE(g["selected"] == "learned" || g["selected"] == "ransac" ||
                g["selected"] == "sc2pcr")
        << g.dump();
    const test::RegisterRun pure = test::run_register(clouds + " --selection pure");
    ASSERT_EQ(pure.code, 0) << pure.out;
    const auto p = json(pure);
    EXPECT_EQ(p["safeguard"], false);
    EXPECT_FALSE(p.contains("selected"));
    const test::CliRun classical =
        test::run_gmf("register", clouds.substr(0, clouds.rfind("--method")) +
                                      "--method ransac --selection safeguard");
    EXPECT_EQ(classical.code, 2);
    EXPECT_THAT(classical.out, HasSubstr("is classical"));
    const test::CliRun dgr_flag = test::run_gmf("register", clouds + " --no-safeguard");
    EXPECT_EQ(dgr_flag.code, 2);
    EXPECT_THAT(dgr_flag.out, HasSubstr("only dgr"));
    EXPECT_THAT(dgr_flag.out, HasSubstr("--selection pure"));
}

}  // namespace
}  // namespace gmf::pipeline
