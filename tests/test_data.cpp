// SPDX-License-Identifier: MIT
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>

#include <cstdlib>
#include <fstream>
#include <iterator>

#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/point_cloud_io.hpp"

namespace gmf::test {

namespace {
std::filesystem::path shared_root() {
    if (const char* env = std::getenv("GMF_SHARED_DIR")) return env;
    return GMF_SHARED_DIR;
}
}  // namespace

std::filesystem::path real_data(const std::string& rel) {
    return shared_root() / "data" / "real" / rel;
}

std::filesystem::path reference_data(const std::string& rel) {
    return shared_root() / "data" / "reference" / rel;
}

std::filesystem::path real_pair06_dir() {
    return real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
}

std::filesystem::path real_pair06_frames() {
    return real_data("3dmatch_rgbd_7scenes_redkitchen/rgbd-frames");
}

RealPair06 load_real_pair06() {
    RealPair06 r;
    const auto dir = real_pair06_dir();
    r.frames = real_pair06_frames();
    r.src = io::read_point_cloud(dir / "cloud_bin_6.ply");
    r.tgt = io::read_point_cloud(dir / "cloud_bin_0.ply");
    r.T_tgt_src = io::read_pose(dir / "gt_T_0_6.txt");
    r.src_frame = io::read_rgbd_frame(r.frames, 300);
    r.tgt_frame = io::read_rgbd_frame(r.frames, 0);
    r.K = io::read_intrinsics(r.frames / "camera-intrinsics.txt");
    return r;
}

Correspondences real_pair06_correspondences(const RealPair06& pair, std::size_t stride) {
    const geometry::KDTree3 tree(pair.tgt.points);
    const Eigen::Matrix3d R = pair.T_tgt_src.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = pair.T_tgt_src.topRightCorner<3, 1>();
    Correspondences c;
    for (std::size_t k = 0; k < pair.src.size(); k += stride) {
        c.src.push_back(pair.src.points[k]);
        c.tgt.push_back(pair.tgt.points[std::size_t(tree.nearest(R * pair.src.points[k] + t))]);
        c.src.push_back(pair.src.points[k]);
        c.tgt.push_back(pair.tgt.points[(k * 7919) % pair.tgt.size()]);
    }
    return c;
}

std::filesystem::path scratch_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "gmf";
    auto dir = std::filesystem::temp_directory_path() /
               ("gmf_test_" + std::to_string(::getpid()) + "_" + name);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

std::string gmf_binary() { return GMF_BINARY; }

RegisterRun run_register(const std::string& args) {
    static int counter = 0;
    const auto file = std::filesystem::temp_directory_path() /
                      ("gmf_register_" + std::to_string(::getpid()) + "_" +
                       std::to_string(counter++) + ".json");
    std::filesystem::remove(file);
    RegisterRun r;
    static_cast<CliRun&>(r) = run_gmf("register", args + " --json '" + file.string() + "'");
    std::ifstream in(file);
    r.json.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    std::filesystem::remove(file);
    return r;
}

CliRun run_gmf(const std::string& verb, const std::string& args) {
    CliRun r;
    const std::string cmd = gmf_binary() + " " + verb + " " + args + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return r;
    std::array<char, 4096> buf{};
    while (fgets(buf.data(), buf.size(), pipe)) r.out += buf.data();
    const int status = pclose(pipe);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

}  // namespace gmf::test
