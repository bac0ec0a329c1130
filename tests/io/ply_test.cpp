// SPDX-License-Identifier: MIT
#include "gmf/io/ply.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <tuple>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;

template <typename T>
void put(std::string* s, T v, bool big = false) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big) {
        for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    }
    s->append(b, sizeof(T));
}

TEST(PlyReader, RealGeoTransformerFragments) {
    const auto dir =
        gmf::test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
    GMF_REQUIRE_DATA(dir);
    const PointCloud c0 = read_ply(dir / "cloud_bin_0.ply");
    const PointCloud c6 = read_ply(dir / "cloud_bin_6.ply");
    EXPECT_EQ(c0.size(), 18977u);
    EXPECT_EQ(c6.size(), 15953u);
    EXPECT_FALSE(c0.has_colors());
    EXPECT_FALSE(c0.has_normals());
    // First and last vertex, decoded independently from the file's bytes.
    EXPECT_EQ(c0.points.front(),
              Eigen::Vector3d(0.04799997806549072, 0.21599996089935303, 0.800000011920929));
    EXPECT_EQ(c0.points.back(),
              Eigen::Vector3d(-0.437999963760376, -1.3259999752044678, 3.4820001125335693));
}

TEST(PlyReader, RealMacAndPredatorFragments) {
    const auto a = gmf::test::real_data(
        "3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59/cloud_bin_59.ply");
    const auto b = gmf::test::real_data(
        "3dmatch_fragments_redkitchen/predator_demo_pair_21_34/cloud_bin_21.ply");
    GMF_REQUIRE_DATA(a);
    EXPECT_EQ(read_ply(a).size(), 251544u);
    EXPECT_EQ(read_ply(b).size(), 25337u);
}

class PlyRoundTrip : public ::testing::TestWithParam<std::tuple<PlyFormat, bool>> {};

TEST_P(PlyRoundTrip, PointsColorsNormals) {
    const auto [format, as_double] = GetParam();
    const PointCloud cloud = gmf::test::random_cloud(500, 7);
    const auto path = gmf::test::scratch_dir() / "round.ply";
    write_ply(path, cloud, format, as_double);
    const PointCloud back = read_ply(path);
    ASSERT_EQ(back.size(), cloud.size());
    ASSERT_TRUE(back.has_colors());
    ASSERT_TRUE(back.has_normals());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3d want =
            as_double ? cloud.points[i] : gmf::test::as_float(cloud.points[i]);
        ASSERT_EQ(back.points[i], want) << i;
        ASSERT_EQ(back.colors[i], cloud.colors[i]) << i;
        ASSERT_EQ(back.normals[i], gmf::test::as_float(cloud.normals[i])) << i;
    }
    // The float32 variant is not exact in double: check the round trip really lost the bits.
    if (!as_double) EXPECT_NE(back.points[0], cloud.points[0]);
}

INSTANTIATE_TEST_SUITE_P(AllFormats, PlyRoundTrip,
                         ::testing::Combine(::testing::Values(PlyFormat::kAscii,
                                                              PlyFormat::kBinaryLittleEndian,
                                                              PlyFormat::kBinaryBigEndian),
                                            ::testing::Bool()));

TEST(PlyWriter, FileSizeOfBinaryLayout) {
    PointCloud cloud = gmf::test::random_cloud(100, 3);
    const std::string bytes = format_ply(cloud, PlyFormat::kBinaryLittleEndian, false);
    const std::size_t header = bytes.find("end_header\n") + 11;
    EXPECT_EQ(bytes.size() - header, 100u * (12 + 12 + 3));
    cloud.colors.clear();
    cloud.normals.clear();
    const std::string xyz = format_ply(cloud, PlyFormat::kBinaryBigEndian, true);
    EXPECT_EQ(xyz.size() - (xyz.find("end_header\n") + 11), 100u * 24);
}

TEST(PlyWriter, RejectsNonFiniteAndBadColours) {
    PointCloud c = gmf::test::random_cloud(3, 1);
    c.points[1].y() = std::numeric_limits<double>::quiet_NaN();
    const auto dir = gmf::test::scratch_dir();
    EXPECT_TRUE(
        (throws_with<InvalidArgument>([&] { write_ply(dir / "a.ply", c); }, {"a.ply", "point 1"})));
    c = gmf::test::random_cloud(3, 1);
    c.colors[2].x() = 1.5;
    EXPECT_TRUE((
        throws_with<InvalidArgument>([&] { write_ply(dir / "a.ply", c); }, {"a.ply", "colour 2"})));
    c = gmf::test::random_cloud(3, 1);
    c.points[0].x() = 1e300;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_ply(dir / "a.ply", c); }, {"float32"})));
    EXPECT_NO_THROW(write_ply(dir / "a.ply", c, PlyFormat::kBinaryLittleEndian, true));
    EXPECT_FALSE(std::filesystem::exists(dir / ("a.ply.tmp." + std::to_string(::getpid()))));
}

TEST(PlyReader, SkipsOtherPropertiesAndFaceListsAscii) {
    const std::string text =
        "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info x\r\n"
        "element vertex 3\r\nproperty double x\r\nproperty float intensity\r\nproperty float y\r\n"
        "property float z\r\nproperty uchar red\r\nproperty uchar green\r\nproperty uchar blue\r\n"
        "element face 2\r\nproperty list uchar int vertex_indices\r\nproperty uchar flags\r\n"
        "end_header\r\n"
        "1.5 9 2 3 255 0 51\r\n-1 9 -2 -3e-1 0 255 102\r\n0 9 0 0 1 2 3\r\n"
        "3 0 1 2 7\r\n4 0 1 2 0 8\r\n";
    const PointCloud c = parse_ply(text, "hand.ply");
    ASSERT_EQ(c.size(), 3u);
    EXPECT_EQ(c.points[0], Eigen::Vector3d(1.5, 2, 3));
    EXPECT_EQ(c.points[1], Eigen::Vector3d(-1, -2, double(-0.3f)));
    EXPECT_EQ(c.colors[0], Eigen::Vector3d(1.0, 0.0, 0.2));
    EXPECT_EQ(c.colors[1], Eigen::Vector3d(0.0, 1.0, 0.4));
    EXPECT_FALSE(c.has_normals());
}

TEST(PlyReader, SkipsFaceListsBinaryBigEndianWithFloatColours) {
    // Faces before vertices, so a wrong list skip would misplace every vertex.
    std::string s =
        "ply\nformat binary_big_endian 1.0\nelement face 2\nproperty list uchar int vi\n"
        "element vertex 2\nproperty short id\nproperty float x\nproperty float y\n"
        "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
        "property float red\nproperty float green\nproperty float blue\nend_header\n";
    put<std::uint8_t>(&s, 3);
    for (int k : {0, 1, 2}) put<std::int32_t>(&s, k, true);
    put<std::uint8_t>(&s, 0);  // an empty list
    for (int v = 0; v < 2; ++v) {
        put<std::int16_t>(&s, 77, true);
        for (float f : {1.0f + v, 2.0f, 3.0f, 0.0f, 0.0f, 1.0f, 0.25f, 0.5f, 1.0f})
            put(&s, f, true);
    }
    const PointCloud c = parse_ply(s, "be.ply");
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.points[1], Eigen::Vector3d(2, 2, 3));
    EXPECT_EQ(c.normals[0], Eigen::Vector3d(0, 0, 1));
    EXPECT_EQ(c.colors[1], Eigen::Vector3d(0.25, 0.5, 1.0));
}

TEST(PlyReader, ZeroVerticesIsAnEmptyCloud) {
    const PointCloud c = parse_ply(
        "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n",
        "empty.ply");
    EXPECT_TRUE(c.empty());
    // and round trip of an empty cloud
    const auto path = gmf::test::scratch_dir() / "e.ply";
    write_ply(path, PointCloud{}, PlyFormat::kAscii);
    EXPECT_TRUE(read_ply(path).empty());
}

const char* kXyzHeader =
    "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n"
    "property float y\nproperty float z\nend_header\n";

TEST(PlyReader, RejectsBadInputsWithNameAndReason) {
    const auto missing = gmf::test::scratch_dir() / "nope.ply";
    EXPECT_TRUE((throws_with<IoError>([&] { read_ply(missing); }, {"nope.ply", "cannot open"})));

    struct Case {
        std::string bytes;
        std::vector<std::string> parts;
    };
    std::string truncated = kXyzHeader;
    for (int k = 0; k < 5; ++k) put(&truncated, 1.0f);  // 5 of 6 floats
    std::string trailing = kXyzHeader;
    for (int k = 0; k < 7; ++k) put(&trailing, 1.0f);
    std::string inf = kXyzHeader;
    for (float f : {1.0f, 2.0f, 3.0f, 4.0f, std::numeric_limits<float>::infinity(), 6.0f}) {
        put(&inf, f);
    }
    const std::string face_header =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
        "property float y\nproperty float z\nelement face 1\nproperty list uint uchar vi\n"
        "end_header\n";
    std::string long_list = face_header;
    for (int k = 0; k < 3; ++k) put(&long_list, 0.5f);
    put<std::uint32_t>(&long_list, 4000000000u);
    long_list += "abc";
    const std::vector<Case> cases = {
        {"", {"bad.ply", "line 1", "not a PLY file"}},
        {"plx\nformat ascii 1.0\n", {"bad.ply", "not a PLY file"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
         {"bad.ply", "line 4", "missing end_header"}},
        {"ply\nformat binary_middle_endian 1.0\nend_header\n", {"line 2", "unknown format"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float32x x\nend_header\n",
         {"line 4", "unknown type"}},
        {"ply\nformat ascii 1.0\nelement vertex one\nend_header\n", {"line 3", "element"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nfoo bar\nend_header\n",
         {"line 5", "unknown header keyword 'foo'"}},
        {"ply\nelement vertex 0\nproperty float x\nproperty float y\nproperty float "
         "z\nend_header\n",
         {"no format line"}},
        {"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vi\nend_header\n",
         {"no 'vertex' element"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "end_header\n1 2\n",
         {"line 3", "lacks x, y or z"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nproperty uchar red\nend_header\n1 2 3 4\n",
         {"some of red/green/blue"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\n"
         "property float y\nproperty float z\nend_header\n1 2 3 4\n",
         {"is a list"}},
        {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n1 2 3\n4 nan 6\n",
         {"bad.ply", "line 9", "vertex 1, property y", "non-finite"}},
        {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n1 2 3\n4 5\n",
         {"bad.ply", "vertex 1, property z", "truncated"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n1 2 3 4\n",
         {"line 8", "after the last element"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n1 2 zz\n",
         {"line 8", "not a number: 'zz'"}},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nproperty float red\nproperty float green\nproperty float blue\n"
         "end_header\n1 2 3 0 255 0\n",
         {"vertex 0, property green", "outside [0, 1]"}},
        {truncated, {"bad.ply", "declares 2 rows", "truncated"}},
        {trailing, {"bad.ply", "4 bytes after the last element"}},
        {inf, {"bad.ply", "vertex 1, property y", "non-finite value inf"}},
        {long_list, {"face 0, property vi", "truncated"}},
        // A hostile count: must fail on the size check, not allocate 10^12 points.
        {"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n"
         "property float y\nproperty float z\nend_header\nabcdefghijkl",
         {"bad.ply", "line 3", "declares 1000000000000 rows", "12 bytes"}},
        {"ply\nformat ascii 1.0\nelement vertex 18446744073709551615\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n1 2 3\n",
         {"line 3", "declares"}},
    };
    for (const Case& c : cases) {
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_ply(c.bytes, "bad.ply"); }, c.parts))
            << "input: " << c.bytes.substr(0, 200);
    }
}

TEST(PlyReader, FileNameAppearsForReadPly) {
    const auto path = gmf::test::scratch_dir() / "broken_file.ply";
    write_file_atomic(path, std::string(kXyzHeader) + "xx");
    EXPECT_TRUE((
        throws_with<FormatError>([&] { read_ply(path); }, {"broken_file.ply", "declares 2 rows"})));
}

TEST(PlyReader, AsciiFloatPropertiesRoundToFloat32AtTheRangeEdge) {
    const std::string head =
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property double z\nend_header\n";
    // FLT_MAX's shortest text is slightly above FLT_MAX yet rounds to it; a double property
    // keeps what the text says.
    const PointCloud c = parse_ply(head + "3.4028235e+38 -0.1 0.1\n", "edge.ply");
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c.points[0].x(), double(std::numeric_limits<float>::max()));
    EXPECT_EQ(c.points[0].y(), double(-0.1f));
    EXPECT_EQ(c.points[0].z(), 0.1);
    // Beyond float range: the float is infinite, which is an error, not undefined behaviour.
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_ply(head + "3.5e38 0 0\n", "edge.ply"); },
                                          {"edge.ply", "vertex 0, property x", "non-finite"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_ply(head + "0 -1e300 0\n", "edge.ply"); },
                                          {"vertex 0, property y", "non-finite value -inf"})));
    EXPECT_EQ(parse_ply(head + "0 0 1e300\n", "edge.ply").points[0].z(), 1e300);
}

TEST(PlyReader, AsciiCountBeyondTheBodyIsReportedWhereTheBodyEnds) {
    // 10^6 rows announced, 166667 present: the count passes the 1-byte-per-row bound, so the
    // reader reports the row where the body ends (and reserves only what the body can hold).
    std::string text =
        "ply\nformat ascii 1.0\nelement vertex 1000000\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n";
    std::string body;
    while (body.size() < 1000000) body += "1 2 3\n";
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_ply(text + body, "big.ply"); },
                                          {"big.ply", "vertex 166667, property x", "truncated"})));
}

TEST(PlyReader, DuplicateElementAndPropertyNames) {
    EXPECT_TRUE((throws_with<FormatError>(
        [&] {
            parse_ply(
                "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                "property float x\nend_header\n",
                "dup.ply");
        },
        {"dup.ply", "line 6", "second property 'x'"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] {
            parse_ply(
                "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nelement face 0\n"
                "element vertex 0\nend_header\n",
                "dup.ply");
        },
        {"dup.ply", "line 6", "second element 'vertex'"})));
    // The same property name in two elements is fine.
    const PointCloud c = parse_ply(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nelement extra 1\nproperty float x\nend_header\n1 2 3\n4\n",
        "ok.ply");
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c.points[0], Eigen::Vector3d(1, 2, 3));
}

}  // namespace
}  // namespace gmf::io
