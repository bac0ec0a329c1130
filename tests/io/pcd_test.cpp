// SPDX-License-Identifier: MIT
#include "gmf/io/pcd.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <unordered_set>

#include "gmf/core/error.hpp"
#include "gmf/io/ply.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;

void put(std::string* s, float v) {
    char b[4];
    std::memcpy(b, &v, 4);
    s->append(b, 4);
}

TEST(PcdReader, RealMacFragmentsContainGeoTransformerFragment) {
    const auto dir = gmf::test::real_data("3dmatch_fragments_redkitchen/mac_demo_pair_0_7");
    GMF_REQUIRE_DATA(dir);
    const PointCloud full0 = read_pcd(dir / "cloud_bin_0.pcd");
    EXPECT_EQ(full0.size(), 258342u);
    EXPECT_EQ(read_pcd(dir / "cloud_bin_7.pcd").size(), 246311u);
    EXPECT_EQ(full0.points.front(),
              Eigen::Vector3d(0.04799997806549072, 0.21599996089935303, 0.800000011920929));
    // SOURCES.md: the GeoTransformer cloud_bin_0 (PLY) is an exact subset of this PCD. Reading both
    // formats must give bit-identical points.
    const auto ply = gmf::test::real_data(
        "3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6/cloud_bin_0.ply");
    struct Hash {
        std::size_t operator()(const Eigen::Vector3d& v) const {
            std::size_t h = 0;
            for (int k = 0; k < 3; ++k) h = h * 1000003u ^ std::hash<double>()(v[k]);
            return h;
        }
    };
    std::unordered_set<Eigen::Vector3d, Hash> set(full0.points.begin(), full0.points.end());
    std::size_t found = 0;
    const PointCloud sub = read_ply(ply);
    for (const auto& p : sub.points) found += set.count(p);
    EXPECT_EQ(found, sub.size());
}

class PcdRoundTrip : public ::testing::TestWithParam<bool> {};

TEST_P(PcdRoundTrip, PointsColorsNormals) {
    const bool binary = GetParam();
    const auto dir = gmf::test::scratch_dir();
    for (int variant = 0; variant < 2; ++variant) {
        const PointCloud cloud = gmf::test::random_cloud(300, 11, variant == 0, variant == 0);
        write_pcd(dir / "r.pcd", cloud, binary);
        const PointCloud back = read_pcd(dir / "r.pcd");
        ASSERT_EQ(back.size(), cloud.size());
        ASSERT_EQ(back.has_colors(), variant == 0);
        ASSERT_EQ(back.has_normals(), variant == 0);
        for (std::size_t i = 0; i < cloud.size(); ++i) {
            ASSERT_EQ(back.points[i], gmf::test::as_float(cloud.points[i]));
            if (variant == 0) {
                ASSERT_EQ(back.colors[i], cloud.colors[i]);
                ASSERT_EQ(back.normals[i], gmf::test::as_float(cloud.normals[i]));
            }
        }
    }
}

INSTANTIATE_TEST_SUITE_P(AsciiAndBinary, PcdRoundTrip, ::testing::Bool());

TEST(PcdReader, AsciiPclStyleFloatRgbAndPadding) {
    // PCL's PointXYZRGB keeps the packed colour's bits in a float and prints that float; 9
    // significant digits are enough to get the bits back.
    const std::uint32_t packed = 0x00ff8001;
    float f;
    std::memcpy(&f, &packed, 4);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", double(f));
    const std::string text = std::string(
                                 "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z _ rgb\nSIZE 4 4 4 1 4\n"
                                 "TYPE F F F U F\nCOUNT 1 1 1 3 1\nWIDTH 2\nHEIGHT 1\n"
                                 "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
                                 "1 2 3 0 0 0 ") +
                             buf + "\r\n-1 -2 -3.5 9 9 9 " + buf + "\r\n";
    const PointCloud c = parse_pcd(text, "pcl.pcd");
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.points[1], Eigen::Vector3d(-1, -2, -3.5));
    EXPECT_EQ(c.colors[0], Eigen::Vector3d(1.0, 128.0 / 255.0, 1.0 / 255.0));
}

TEST(PcdReader, OrganisedCloudNaNRejectedOrDropped) {
    std::string s =
        "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\n"
        "POINTS 4\nDATA binary\n";
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (float v : {1.f, 2.f, 3.f, nan, nan, nan, 4.f, 5.f, 6.f, nan, nan, nan}) put(&s, v);
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_pcd(s, "org.pcd"); },
                                          {"org.pcd", "point 1", "NaN", "drop_nan"})));
    PcdOptions drop;
    drop.drop_nan = true;
    const PointCloud c = parse_pcd(s, "org.pcd", drop);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.points[1], Eigen::Vector3d(4, 5, 6));
}

TEST(PcdReader, RejectsBadInputsWithNameAndReason) {
    EXPECT_TRUE((throws_with<IoError>([&] { read_pcd(gmf::test::scratch_dir() / "gone.pcd"); },
                                      {"gone.pcd", "cannot open"})));
    const std::string head =
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n";
    std::string truncated = head + "DATA binary\n";
    for (int k = 0; k < 5; ++k) put(&truncated, 1.0f);
    std::string inf = head + "DATA binary\n";
    for (float v : {1.f, 2.f, 3.f, 4.f, 5.f, std::numeric_limits<float>::infinity()}) put(&inf, v);
    const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
        {head + "DATA binary_compressed\n",
         {"bad.pcd", "line 8", "binary_compressed", "not supported"}},
        {head, {"bad.pcd", "missing DATA"}},
        {head + "DATA zip\n", {"line 8", "unknown DATA 'zip'"}},
        {truncated, {"bad.pcd", "binary body has 20 bytes", "truncated"}},
        {inf, {"bad.pcd", "point 1", "z is infinite"}},
        {head + "DATA ascii\n1 2 3\n4 5\n", {"line 10", "expected 3 values, got 2"}},
        {head + "DATA ascii\n1 2 3\n", {"truncated: 1 of 2 points"}},
        {head + "DATA ascii\n1 2 3\n4 5 6\n7 8 9\n", {"line 11", "more rows than POINTS"}},
        {head + "DATA ascii\n1 2 3\n4 five 6\n", {"line 10", "not a number: 'five'"}},
        {head + "DATA ascii\n1 2 3\n4 nan 6\n", {"line 10", "point 1", "y is NaN"}},
        {"FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
         {"line 6", "one entry per field"}},
        {"FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
         {"unsupported SIZE '3'"}},
        {"FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n",
         {"lacks x, y or z"}},
        {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\nPOINTS 2\nDATA ascii\n",
         {"differs from POINTS 2"}},
        {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nCOLOUR 3\nDATA ascii\n1 2 3\n",
         {"line 6", "unknown header keyword 'COLOUR'"}},
        // A hostile count: refused by the size check, before any allocation.
        {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000\nPOINTS 4000000000\nDATA ascii\n"
         "1 2 3\n",
         {"POINTS 4000000000 is more than"}},
        {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000\nPOINTS 4000000000\n"
         "DATA binary\n123456789012",
         {"binary body has 12 bytes", "truncated"}},
    };
    for (const auto& [bytes, parts] : cases) {
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_pcd(bytes, "bad.pcd"); }, parts))
            << "input: " << bytes.substr(0, 200);
    }
}

TEST(PcdReader, ZeroPointsIsAnEmptyCloud) {
    EXPECT_TRUE(
        parse_pcd("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nPOINTS 0\nDATA binary\n", "e.pcd")
            .empty());
}

TEST(PcdReader, DuplicateFieldNamesEvenAcrossFieldsLines) {
    const std::string rest = "SIZE 4 4 4 4\nTYPE F F F F\nWIDTH 0\nDATA ascii\n";
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_pcd("FIELDS x y z y\n" + rest, "dup.pcd"); },
                                          {"dup.pcd", "line 1", "field twice: 'y'"})));
    EXPECT_TRUE(
        (throws_with<FormatError>([&] { parse_pcd("FIELDS x y\nFIELDS z x\n" + rest, "dup.pcd"); },
                                  {"dup.pcd", "line 2", "field twice: 'x'"})));
    // "_" padding may repeat.
    EXPECT_TRUE(parse_pcd("FIELDS x _ y _ z\nSIZE 4 1 4 1 4\nTYPE F U F U F\nWIDTH 0\nDATA ascii\n",
                          "pad.pcd")
                    .empty());
}

}  // namespace
}  // namespace gmf::io
