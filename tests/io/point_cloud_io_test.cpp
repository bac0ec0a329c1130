// SPDX-License-Identifier: MIT
// read_point_cloud / write_point_cloud: the extension picks the format, and every way a file can
// be unusable (missing, a directory, empty, NaN points) is an error that names the file.
#include "gmf/io/point_cloud_io.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/kitti.hpp"
#include "gmf/io/pcd.hpp"
#include "gmf/io/ply.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;

TEST(PointCloudIo, EachExtensionRoundTrips) {
    const auto dir = gmf::test::scratch_dir();
    const PointCloud c = gmf::test::random_cloud(40, 3);
    for (const char* name : {"a.ply", "b.PCD", "c.bin"}) {
        write_point_cloud(dir / name, c);
        const PointCloud back = read_point_cloud(dir / name);
        ASSERT_EQ(back.size(), c.size()) << name;
        for (std::size_t i = 0; i < c.size(); ++i) {
            ASSERT_EQ(back.points[i], gmf::test::as_float(c.points[i])) << name;
        }
        // .bin keeps only x, y, z; .ply and .pcd keep colours and normals.
        EXPECT_EQ(back.has_colors(), std::string(name) != "c.bin") << name;
        EXPECT_EQ(back.has_normals(), std::string(name) != "c.bin") << name;
    }
    EXPECT_EQ(std::filesystem::file_size(dir / "c.bin"), 40u * 16);
}

TEST(PointCloudIo, MissingFileOrDirectoryNamesThePath) {
    const auto dir = gmf::test::scratch_dir();
    for (const char* name : {"missing.ply", "missing.pcd", "missing.bin"}) {
        EXPECT_TRUE((throws_with<IoError>([&] { read_point_cloud(dir / name); },
                                          {(dir / name).string(), "cannot open"})))
            << name;
    }
    std::filesystem::create_directories(dir / "folder.ply");
    EXPECT_TRUE((throws_with<IoError>([&] { read_point_cloud(dir / "folder.ply"); },
                                      {"folder.ply", "not a regular file"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "cloud.xyz"); },
                                          {"cloud.xyz", "'.xyz'", ".ply, .pcd, .bin"})));
}

TEST(PointCloudIo, EmptyFilesAreErrorsNamingTheFile) {
    const auto dir = gmf::test::scratch_dir();
    write_file_atomic(dir / "empty.ply", "");
    write_file_atomic(dir / "empty.pcd", "");
    write_file_atomic(dir / "blank.ply", "\n\n");
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "empty.ply"); },
                                          {"empty.ply", "not a PLY file"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "empty.pcd"); },
                                          {"empty.pcd", "missing DATA line"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "blank.ply"); },
                                          {"blank.ply", "line 1", "not a PLY file"})));
    // A header that announces 0 points is a valid empty cloud (ply.hpp, pcd.hpp), and so is an
    // empty KITTI scan (a velodyne sweep can be empty); callers that need points check size().
    write_point_cloud(dir / "none.ply", PointCloud{});
    write_point_cloud(dir / "none.pcd", PointCloud{});
    write_file_atomic(dir / "none.bin", "");
    for (const char* name : {"none.ply", "none.pcd", "none.bin"}) {
        EXPECT_TRUE(read_point_cloud(dir / name).empty()) << name;
    }
    // A header that announces points the body lacks is an error.
    write_file_atomic(dir / "short.pcd",
                      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\n"
                      "HEIGHT 1\nPOINTS 5\nDATA binary\n");
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "short.pcd"); },
                                          {"short.pcd", "binary body has 0 bytes", "POINTS 5"})));
}

// Issue 21 item 4: a 40 GB sparse file was read whole (std::bad_alloc), and a 2 GB one cost 2.3 GB
// and seconds before "not a PLY file". The readers map the file and check its header first.
TEST(PointCloudIo, HugeFilesThatAreNotCloudsFailAtTheirHeader) {
    const auto dir = gmf::test::scratch_dir();
    constexpr std::uintmax_t k40GB = 40ull << 30;
    for (const char* name : {"zeros.ply", "zeros.pcd"}) {
        { std::ofstream(dir / name).put('\0'); }
        std::error_code ec;
        std::filesystem::resize_file(dir / name, k40GB, ec);  // sparse: no disk used
        if (ec) GTEST_SKIP() << "this file system cannot hold a 40 GB sparse file: " << ec.message();
        EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / name); },
                                              {(dir / name).string()})))
            << name;
    }
    // A header that promises more rows than the file holds, in a large file.
    const std::string header =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n";
    write_file_atomic(dir / "claims.ply", header);
    std::filesystem::resize_file(dir / "claims.ply", 1ull << 30);
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "claims.ply"); },
                                          {"claims.ply", "declares 1000000000 rows"})));
}

TEST(PointCloudIo, NaNPointsAreErrorsNamingTheFileAndPoint) {
    const auto dir = gmf::test::scratch_dir();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    PointCloud c = gmf::test::random_cloud(10, 8, false, false);

    // PLY: the writer refuses NaN, so patch the bytes of point 6's z.
    std::string ply = format_ply(c);
    const std::size_t body = ply.find("end_header\n") + 11;
    std::memcpy(&ply[body + 6 * 12 + 8], &nan, 4);
    write_file_atomic(dir / "nan.ply", ply);
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "nan.ply"); },
                                          {"nan.ply", "vertex 6, property z", "non-finite"})));

    std::string pcd = format_pcd(c, /*binary=*/true);
    std::memcpy(&pcd[pcd.size() - 10 * 12 + 3 * 12], &nan, 4);  // point 3, x
    write_file_atomic(dir / "nan.pcd", pcd);
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "nan.pcd"); },
                                          {"nan.pcd", "point 3: x is NaN"})));
    // Organised clouds mark holes with NaN: PcdOptions::drop_nan keeps the other points.
    PcdOptions drop;
    drop.drop_nan = true;
    EXPECT_EQ(read_pcd(dir / "nan.pcd", drop).size(), 9u);

    std::string bin(10 * 16, '\0');
    std::memcpy(&bin[16 * 2 + 4], &nan, 4);  // point 2, y
    write_file_atomic(dir / "nan.bin", bin);
    EXPECT_TRUE((throws_with<FormatError>([&] { read_point_cloud(dir / "nan.bin"); },
                                          {"nan.bin", "point 2", "non-finite"})));

    // And the writers refuse to produce such files in the first place.
    c.points[4].y() = std::nan("");
    for (const char* name : {"w.ply", "w.pcd", "w.bin"}) {
        EXPECT_TRUE(
            (throws_with<InvalidArgument>([&] { write_point_cloud(dir / name, c); }, {name})))
            << name;
        EXPECT_FALSE(std::filesystem::exists(dir / name)) << name;
    }
}

}  // namespace
}  // namespace gmf::io
