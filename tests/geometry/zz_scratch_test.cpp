#include <gtest/gtest.h>
#include <omp.h>
#include <chrono>
#include <cmath>
#include <iostream>
#include "estimators/test_scene.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/geometry/normals.hpp"
#include "gmf/geometry/voxel.hpp"
#include "gmf/io/ply.hpp"
#include "test_data.hpp"
namespace gmf::geometry {
static double now_ms() { return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
TEST(Scratch, NativeVsOpen3d) {
    const auto dir = test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
    for (const char* f : {"cloud_bin_0.ply", "cloud_bin_6.ply"}) {
        PointCloud v = voxel_down_sample(io::read_ply(dir / f), 0.05);
        PointCloud a = v, b = v;
        double t0 = now_ms(); estimate_normals(a); double t1 = now_ms(); detail::estimate_normals_open3d(b); double t2 = now_ms();
        double worst = 0; int flips = 0; std::vector<double> ang;
        for (size_t i = 0; i < v.size(); ++i) { double d = a.normals[i].dot(b.normals[i]); if (d < 0) ++flips; ang.push_back(std::acos(std::min(1.0, std::abs(d)))); }
        std::sort(ang.begin(), ang.end());
        std::cout << f << " n " << v.size() << " normals ours " << t1-t0 << " ms o3d " << t2-t1 << " ms; flips " << flips << " angle median " << ang[ang.size()/2] << " p99 " << ang[ang.size()*99/100] << " max " << ang.back() << "\n";
        // FPFH on identical normals
        double t3 = now_ms(); Descriptors fa = compute_fpfh(b); double t4 = now_ms(); Descriptors fb = detail::compute_fpfh_open3d(b); double t5 = now_ms();
        int eq = 0; float w = 0;
        for (Eigen::Index i = 0; i < fa.rows(); ++i) { float d = (fa.row(i)-fb.row(i)).cwiseAbs().maxCoeff(); w = std::max(w,d); eq += d < 1e-5f; }
        std::cout << "  fpfh ours " << t4-t3 << " ms o3d " << t5-t4 << " ms; rows equal(1e-5) " << eq << "/" << fa.rows() << " worst " << w << "\n";
        Descriptors fc = compute_fpfh(a);
        eq = 0; w = 0;
        for (Eigen::Index i = 0; i < fa.rows(); ++i) { float d = (fc.row(i)-fb.row(i)).cwiseAbs().maxCoeff(); w = std::max(w,d); eq += d < 1e-4f; }
        std::cout << "  full native vs full o3d: rows equal(1e-4) " << eq << "/" << fa.rows() << " worst " << w << "\n";
    }
}
}
