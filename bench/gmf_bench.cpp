// SPDX-License-Identifier: MIT
// The spec §6 classical pipeline, stage by stage, on the real 3DMatch redkitchen pair 0-6
// (GeoTransformer's demo fragments): voxel 0.05 m -> normals (0.10 m, 30 nn) -> FPFH (0.25 m,
// 100 nn) for both clouds -> NN matching -> RANSAC. scripts/o3d_fpfh_baseline.py times the same
// stages with Open3D's Python API; bench/run_side_by_side.sh runs both (docs/benchmarks.md).
// The shared data is looked up in $GMF_SHARED_DIR, else ../shared next to the sources.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/geometry/normals.hpp"
#include "gmf/geometry/voxel.hpp"
#include "gmf/io/ply.hpp"

namespace {

using namespace gmf;

std::filesystem::path pair_dir() {
    const char* env = std::getenv("GMF_SHARED_DIR");
    const std::filesystem::path root = env ? env : GMF_SHARED_DIR;
    return root / "data/real/3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6";
}

// Loaded once; every stage's input is precomputed so that each benchmark times one stage only.
struct Inputs {
    PointCloud src_raw, tgt_raw;         // cloud_bin_6 (source), cloud_bin_0 (target)
    PointCloud src_voxel, tgt_voxel;     // after voxel_down_sample
    geometry::Keypoints src_kp, tgt_kp;  // with normals and FPFH
    Correspondences matches;
};

const Inputs& inputs() {
    static const Inputs in = [] {
        Inputs r;
        const auto dir = pair_dir();
        r.src_raw = io::read_ply(dir / "cloud_bin_6.ply");
        r.tgt_raw = io::read_ply(dir / "cloud_bin_0.ply");
        const geometry::FPFHOptions o;
        r.src_voxel = geometry::voxel_down_sample(r.src_raw, o.voxel_size);
        r.tgt_voxel = geometry::voxel_down_sample(r.tgt_raw, o.voxel_size);
        r.src_kp = geometry::fpfh_keypoints(r.src_raw, o);
        r.tgt_kp = geometry::fpfh_keypoints(r.tgt_raw, o);
        r.matches = correspondence::match_descriptors(r.src_kp, r.tgt_kp);
        return r;
    }();
    return in;
}

geometry::NormalOptions normal_options() {
    const geometry::FPFHOptions o;
    geometry::NormalOptions n;
    n.radius = o.normal_radius;
    n.max_nn = o.normal_max_nn;
    return n;
}

void BM_Voxel(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) {
        PointCloud a = geometry::voxel_down_sample(in.src_raw, 0.05);
        PointCloud b = geometry::voxel_down_sample(in.tgt_raw, 0.05);
        benchmark::DoNotOptimize(a.points.data());
        benchmark::DoNotOptimize(b.points.data());
    }
    state.counters["points"] = double(in.src_voxel.size() + in.tgt_voxel.size());
}

void BM_Normals(benchmark::State& state) {
    const Inputs& in = inputs();
    const geometry::NormalOptions n = normal_options();
    PointCloud a = in.src_voxel, b = in.tgt_voxel;
    for (auto _ : state) {
        geometry::estimate_normals(a, n);
        geometry::estimate_normals(b, n);
        benchmark::DoNotOptimize(a.normals.data());
        benchmark::DoNotOptimize(b.normals.data());
    }
}

void BM_FPFH(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) {
        geometry::Descriptors a = geometry::compute_fpfh(in.src_kp.cloud);
        geometry::Descriptors b = geometry::compute_fpfh(in.tgt_kp.cloud);
        benchmark::DoNotOptimize(a.data());
        benchmark::DoNotOptimize(b.data());
    }
}

// The same two stages through Open3D's C++ API (what gmf wrapped before): separates what our
// own code gains from what the Python layer costs.
void BM_NormalsOpen3dCpp(benchmark::State& state) {
    const Inputs& in = inputs();
    const geometry::NormalOptions n = normal_options();
    PointCloud a = in.src_voxel, b = in.tgt_voxel;
    for (auto _ : state) {
        geometry::detail::estimate_normals_open3d(a, n);
        geometry::detail::estimate_normals_open3d(b, n);
        benchmark::DoNotOptimize(a.normals.data());
        benchmark::DoNotOptimize(b.normals.data());
    }
}

void BM_FPFHOpen3dCpp(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) {
        geometry::Descriptors a = geometry::detail::compute_fpfh_open3d(in.src_kp.cloud);
        geometry::Descriptors b = geometry::detail::compute_fpfh_open3d(in.tgt_kp.cloud);
        benchmark::DoNotOptimize(a.data());
        benchmark::DoNotOptimize(b.data());
    }
}

// voxel + normals + FPFH for both clouds, as the pipeline calls it (fpfh_keypoints).
void BM_Features(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) {
        geometry::Keypoints a = geometry::fpfh_keypoints(in.src_raw);
        geometry::Keypoints b = geometry::fpfh_keypoints(in.tgt_raw);
        benchmark::DoNotOptimize(a.features.data());
        benchmark::DoNotOptimize(b.features.data());
    }
}

void BM_Match(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) {
        Correspondences c = correspondence::match_descriptors(in.src_kp, in.tgt_kp);
        benchmark::DoNotOptimize(c.src.data());
    }
    state.counters["correspondences"] = double(in.matches.size());
}

// The same nearest-neighbour search through the 33-D k-d tree that matching used before
// geometry/descriptor_scan.hpp (same rows but for exact ties): the scan's speed-up, side by side.
void BM_MatchKDTree(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) {
        const geometry::FeatureKDTree tree(in.tgt_kp.features);
        std::vector<std::int64_t> nn(std::size_t(in.src_kp.features.rows()));
#pragma omp parallel for schedule(dynamic, 64)
        for (Eigen::Index i = 0; i < in.src_kp.features.rows(); ++i) {
            nn[std::size_t(i)] = tree.nearest(in.src_kp.features.row(i).data());
        }
        benchmark::DoNotOptimize(nn.data());
    }
}

// Features + matching: the figure the 1.2x goal of docs/benchmarks.md is about.
void BM_FeaturesAndMatch(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) {
        const geometry::Keypoints a = geometry::fpfh_keypoints(in.src_raw);
        const geometry::Keypoints b = geometry::fpfh_keypoints(in.tgt_raw);
        Correspondences c = correspondence::match_descriptors(a, b);
        benchmark::DoNotOptimize(c.src.data());
    }
}

// Exactly 50k hypotheses: confidence 1 turns the adaptive stop off.
void BM_Ransac50k(benchmark::State& state) {
    const Inputs& in = inputs();
    estimators::RANSACOptions o;
    o.max_iterations = 50000;
    o.confidence = 1.0;
    for (auto _ : state) {
        estimators::RegistrationResult r = estimators::ransac(in.matches, o);
        benchmark::DoNotOptimize(r.T_tgt_src.data());
    }
}

}  // namespace

BENCHMARK(BM_Voxel)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Normals)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FPFH)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NormalsOpen3dCpp)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FPFHOpen3dCpp)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Features)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Match)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MatchKDTree)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FeaturesAndMatch)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Ransac50k)->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    if (!std::filesystem::exists(pair_dir())) {
        std::cerr << "gmf_bench: " << pair_dir().string()
                  << " not found (set GMF_SHARED_DIR to the folder holding data/real)\n";
        return 1;
    }
    benchmark::AddCustomContext("omp_threads", std::to_string(omp_get_max_threads()));
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
