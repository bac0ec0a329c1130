// SPDX-License-Identifier: MIT
#include "gmf/io/npy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/io/atomic_file.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;

std::filesystem::path fixture(const std::string& name) {
    return std::filesystem::path(GMF_SOURCE_DIR) / "tests" / "fixtures" / "npz" / name;
}

// A .npy image with the given header dict (padded to 64 like NumPy) and raw data bytes.
std::string npy_bytes(const std::string& dict, const std::string& data, int major = 1) {
    std::string h = dict;
    const std::size_t prefix = major == 1 ? 10 : 12;
    while ((prefix + h.size() + 1) % 64 != 0) h += ' ';
    h += '\n';
    std::string out = "\x93NUMPY";
    out += char(major);
    out += char(0);
    for (std::size_t k = 0; k < (major == 1 ? 2u : 4u); ++k) out += char((h.size() >> (8 * k)) & 0xFF);
    return out + h + data;
}

template <typename T>
std::string raw(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

// Files written by NumPy 1.24 (tests/fixtures/npz/README.md gives the Python lines).
TEST(Npy, FortranOrderIsTransposedToCOrder) {
    const NpyArray a = read_npy(fixture("fortran_f8.npy"));  // arange(6).reshape(2, 3), order F
    EXPECT_EQ(a.dtype, NpyDtype::Float64);
    EXPECT_EQ(a.shape, (std::vector<std::size_t>{2, 3}));
    const Eigen::MatrixXd m = a.to_matrix_d();
    for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 3; ++j) EXPECT_EQ(m(i, j), 3.0 * i + j);
    }
    // A 3-D Fortran array: the C-order walk must give back arange(24) exactly.
    const NpyArray b = read_npy(fixture("fortran_i4_3d.npy"));
    EXPECT_EQ(b.dtype, NpyDtype::Int32);
    EXPECT_EQ(b.shape, (std::vector<std::size_t>{2, 3, 4}));
    const std::vector<std::int64_t> v = b.to_int64s();
    ASSERT_EQ(v.size(), 24u);
    for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], std::int64_t(i));
}

TEST(Npy, BigEndianAndOtherVersionsAndTypes) {
    const NpyArray f = read_npy(fixture("big_endian_f8.npy"));  // arange(6, '>f8') - 2.5, (3, 2)
    EXPECT_EQ(f.dtype, NpyDtype::Float64);
    const Eigen::MatrixXd m = f.to_matrix_d(2);
    ASSERT_EQ(m.rows(), 3);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 2; ++j) EXPECT_EQ(m(i, j), 2.0 * i + j - 2.5);
    }
    const NpyArray i4 = read_npy(fixture("big_endian_i4.npy"));  // arange(6, '>i4') - 3
    EXPECT_EQ(i4.to_int64s(), (std::vector<std::int64_t>{-3, -2, -1, 0, 1, 2}));

    const NpyArray v2 = read_npy(fixture("v2_header.npy"));  // arange(4, '<f4') + 0.25, v2.0
    EXPECT_EQ(v2.dtype, NpyDtype::Float32);
    EXPECT_EQ(v2.to_doubles(), (std::vector<double>{0.25, 1.25, 2.25, 3.25}));
    const NpyArray v3 = read_npy(fixture("v3_header.npy"));  // arange(3, '<u1'), v3.0
    EXPECT_EQ(v3.dtype, NpyDtype::UInt8);
    EXPECT_EQ(v3.to_int64s(), (std::vector<std::int64_t>{0, 1, 2}));

    const NpyArray s = read_npy(fixture("scalar_f8.npy"));  // np.float64(3.5): shape ()
    EXPECT_EQ(s.ndim(), 0u);
    EXPECT_EQ(s.size(), 1u);
    EXPECT_EQ(s.shape_string(), "()");
    EXPECT_EQ(s.scalar(), 3.5);

    const NpyArray b = read_npy(fixture("bool_b1.npy"));  // [[True, False], [False, True]]
    EXPECT_EQ(b.dtype, NpyDtype::Bool);
    EXPECT_EQ(b.to_int64s(), (std::vector<std::int64_t>{1, 0, 0, 1}));
    EXPECT_EQ(b.to_matrix_d(2), Eigen::Matrix2d::Identity());

    const NpyArray u = read_npy(fixture("uint8_u1.npy"));  // arange(250, 256, '<u1')
    EXPECT_EQ(u.shape_string(), "(6,)");
    EXPECT_EQ(u.to_int64s(), (std::vector<std::int64_t>{250, 251, 252, 253, 254, 255}));
    EXPECT_EQ(u.to_matrix_f().rows(), 6);  // a 1-D array reads as N x 1
}

TEST(Npy, ObjectArraysAreRefused) {
    const std::string path = fixture("object.npy").string();
    EXPECT_TRUE(throws_with<FormatError>([&] { read_npy(path); },
                                         {path, "object array", "'|O'", "pickled", "refused"}));
}

// Our writer gives the same bytes as NumPy for the same array (savez_stored.npz holds
// np.arange(12, dtype='<f4').reshape(4, 3) as points.npy, uncompressed).
TEST(Npy, WriterMatchesNumpyBytes) {
    const std::string zip = read_file(fixture("savez_stored.npz"));
    const std::size_t at = zip.find("\x93NUMPY");
    ASSERT_NE(at, std::string::npos);
    std::vector<float> v(12);
    for (int i = 0; i < 12; ++i) v[std::size_t(i)] = float(i);
    const std::string ours = format_npy(NpyArray::from_values({4, 3}, v));
    EXPECT_EQ(ours.size(), 176u);
    EXPECT_EQ(zip.substr(at, ours.size()), ours);
}

TEST(Npy, RoundTripEveryWrittenType) {
    Rng rng(7);
    Eigen::MatrixXf mf(37, 33);
    Eigen::MatrixXd md(5, 4);
    for (Eigen::Index i = 0; i < mf.size(); ++i) mf.data()[i] = float(rng.normal());
    for (Eigen::Index i = 0; i < md.size(); ++i) md.data()[i] = rng.normal() * 1e5;
    const NpyArray af = parse_npy(format_npy(NpyArray::from_matrix(mf)), "f");
    EXPECT_EQ(af.dtype, NpyDtype::Float32);
    EXPECT_EQ(af.to_matrix_f(33), mf);
    const NpyArray ad = parse_npy(format_npy(NpyArray::from_matrix(md)), "d");
    EXPECT_EQ(ad.to_matrix_d(4), md);

    const std::vector<std::int64_t> i64{-(std::int64_t(1) << 53), -1, 0, 7, std::int64_t(1) << 53};
    EXPECT_EQ(parse_npy(format_npy(NpyArray::from_values({5}, i64)), "i").to_int64s(), i64);
    const std::vector<std::int32_t> i32{std::numeric_limits<std::int32_t>::min(), 0, 123456789};
    const NpyArray a32 = parse_npy(format_npy(NpyArray::from_values({3, 1}, i32)), "i32");
    EXPECT_EQ(a32.to_int64s(), (std::vector<std::int64_t>{i32[0], 0, 123456789}));
    const std::vector<std::uint8_t> u8{0, 128, 255};
    EXPECT_EQ(parse_npy(format_npy(NpyArray::from_values({3}, u8)), "u").to_int64s(),
              (std::vector<std::int64_t>{0, 128, 255}));
    // 0-d and empty arrays.
    const NpyArray s = parse_npy(format_npy(NpyArray::from_values({}, std::vector<double>{-0.5})), "s");
    EXPECT_EQ(s.ndim(), 0u);
    EXPECT_EQ(s.scalar(), -0.5);
    const NpyArray e = parse_npy(format_npy(NpyArray::from_values({0, 3}, std::vector<float>{})), "e");
    EXPECT_EQ(e.shape, (std::vector<std::size_t>{0, 3}));
    EXPECT_EQ(e.to_matrix_f(3).rows(), 0);

    // Through a file, atomically.
    const auto dir = gmf::test::scratch_dir();
    write_npy(dir / "m.npy", NpyArray::from_matrix(md));
    EXPECT_EQ(read_npy(dir / "m.npy").to_matrix_d(), md);
    const std::string bytes = read_file(dir / "m.npy");
    EXPECT_EQ(bytes.size() - 5 * 4 * 8, 128u);  // header padded to 64 bytes, as NumPy does
    EXPECT_EQ(bytes[127], '\n');

    EXPECT_THROW(NpyArray::from_values({2, 2}, std::vector<float>{1, 2, 3}), InvalidArgument);
}

// PointDSC reference tensors (shared/data/reference/pointdsc_3dmatch, dumped from its PyTorch run)
// and GeoTransformer's gt.npy of the 3DMatch pair 0-6, checked against the published matrix.
TEST(Npy, RealFiles) {
    const auto pair = gmf::test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
    GMF_REQUIRE_DATA(pair);
    const NpyArray gt = read_npy(pair / "gt.npy");
    EXPECT_EQ(gt.dtype, NpyDtype::Float64);
    const Eigen::MatrixXd T = gt.to_matrix_d(4);
    std::ifstream txt(pair / "gt_T_0_6.txt");
    Eigen::Matrix4d ref;
    for (int i = 0; i < 16; ++i) txt >> ref(i / 4, i % 4);
    ASSERT_TRUE(txt);
    EXPECT_LT((T - ref).cwiseAbs().maxCoeff(), 5e-10);  // the text has 9 decimals
    EXPECT_DOUBLE_EQ(T(0, 0), 0.955870957);

    const auto ref_dir = gmf::test::reference_data("pointdsc_3dmatch/case_n1000_npy");
    GMF_REQUIRE_DATA(ref_dir);
    const NpyArray kp = read_npy(ref_dir / "src_keypts.npy");  // (1, 1000, 3) float32
    EXPECT_EQ(kp.shape_string(), "(1, 1000, 3)");
    const Eigen::MatrixXf k = kp.to_matrix_f(3);
    ASSERT_EQ(k.rows(), 1000);
    EXPECT_EQ(k(0, 0), 1.8199073f);
    EXPECT_EQ(k(999, 2), 2.3280466f);
    EXPECT_NEAR(k.cast<double>().sum(), 4478.0523946787, 1e-6);  // NumPy's float64 sum
    const NpyArray idx = read_npy(ref_dir / "seed_knn_idx.npy");  // (1, 100, 40) int64
    EXPECT_EQ(idx.dtype, NpyDtype::Int64);
    const std::vector<std::int64_t> iv = idx.to_int64s();
    std::int64_t sum = 0, mx = 0;
    for (auto x : iv) sum += x, mx = std::max(mx, x);
    EXPECT_EQ(sum, 2046808);
    EXPECT_EQ(mx, 999);
    EXPECT_EQ((std::vector<std::int64_t>(iv.begin(), iv.begin() + 5)),
              (std::vector<std::int64_t>{29, 725, 943, 900, 689}));
}

TEST(Npy, ErrorsNameTheFileAndTheProblem) {
    const std::string d4 = raw(std::vector<float>{1, 2, 3, 4});
    const std::string good = npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }", d4);
    ASSERT_EQ(parse_npy(good, "x.npy").to_doubles(), (std::vector<double>{1, 2, 3, 4}));
    // Python 2 spelling, double quotes and version 2.0 are accepted too.
    EXPECT_EQ(parse_npy(npy_bytes("{\"descr\": \"<f4\", \"fortran_order\": False, \"shape\": (2L, 2L)}", d4, 2), "x")
                  .size(),
              4u);

    const auto expect_format = [](const std::string& bytes, const std::vector<std::string>& parts) {
        std::vector<std::string> all = parts;
        all.push_back("bad.npy");
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_npy(bytes, "bad.npy"); }, all));
    };
    expect_format("PK\x03\x04 not numpy", {"not a .npy file", "magic"});
    expect_format(good.substr(0, 9), {"truncated .npy header"});
    expect_format(good.substr(0, 40), {"truncated .npy header", "claims 118 bytes"});
    std::string v4 = good;
    v4[6] = 4;
    expect_format(v4, {"unsupported .npy version 4.0"});
    expect_format(npy_bytes("{'descr': '<f4', 'fortran_order': Nope, 'shape': (2, 2), }", d4),
                  {"header does not parse", "True or False"});
    expect_format(npy_bytes("{'descr': '<f4', 'shape': (4,), }", d4), {"missing key", "fortran_order"});
    expect_format(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (4,), 'x': 1}", d4),
                  {"unexpected key 'x'"});
    expect_format(npy_bytes("['descr', '<f4']", d4), {"header does not parse", "expected '{'"});
    expect_format(npy_bytes("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (4,), }", d4),
                  {"structured dtypes"});
    expect_format(npy_bytes("{'descr': '<c8', 'fortran_order': False, 'shape': (2,), }", d4),
                  {"unsupported dtype '<c8'", "complex"});
    expect_format(npy_bytes("{'descr': '<f2', 'fortran_order': False, 'shape': (8,), }", d4),
                  {"unsupported dtype '<f2'", "float16"});
    expect_format(npy_bytes("{'descr': '<U1', 'fortran_order': False, 'shape': (4,), }", d4),
                  {"unsupported dtype '<U1'", "string"});
    expect_format(npy_bytes("{'descr': '|O', 'fortran_order': False, 'shape': (2,), }", d4),
                  {"object array", "pickled"});
    expect_format(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }", d4),
                  {"data size does not match the shape", "(2, 3) <f4 = 24 bytes", "16 bytes of data"});
    expect_format(good + "x", {"data size does not match the shape", "17 bytes of data"});
    expect_format(npy_bytes("{'descr': '<f8', 'fortran_order': False, 'shape': "
                            "(4294967296, 4294967296, 4294967296), }", d4),
                  {"data size does not match", "over 2^64 bytes"});

    // Accessors: the request does not fit the array.
    const NpyArray a = parse_npy(good, "cache.npz:feature");
    EXPECT_TRUE(throws_with<FormatError>([&] { a.to_matrix_f(3); },
                                         {"cache.npz:feature", "(2, 2)", "expected 3"}));
    EXPECT_TRUE(throws_with<FormatError>([&] { a.to_int64s(); },
                                         {"cache.npz:feature", "integer", "float32"}));
    EXPECT_TRUE(throws_with<FormatError>([&] { a.scalar(); }, {"single value", "(2, 2)"}));
    const NpyArray cube = parse_npy(
        npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 1, 2), }", d4), "c.npy");
    EXPECT_TRUE(throws_with<FormatError>([&] { cube.to_matrix_d(); }, {"c.npy", "(2, 1, 2)", "not a matrix"}));
    const NpyArray big = NpyArray::from_values({2}, std::vector<std::int64_t>{1, (std::int64_t(1) << 53) + 1});
    EXPECT_TRUE(throws_with<FormatError>([&] { big.to_doubles(); }, {"element 1", "no exact double"}));
    const NpyArray huge = NpyArray::from_values({1, 1}, std::vector<double>{1e300});
    EXPECT_TRUE(throws_with<FormatError>([&] { huge.to_matrix_f(); }, {"beyond float32"}));
    const NpyArray wide = NpyArray::from_values({1, 1}, std::vector<std::int32_t>{16777217});
    EXPECT_TRUE(throws_with<FormatError>([&] { wide.to_matrix_f(); }, {"no exact float"}));
    EXPECT_EQ(NpyArray::from_values({1, 1}, std::vector<std::int32_t>{16777216}).to_matrix_f()(0, 0),
              16777216.0f);
}

}  // namespace
}  // namespace gmf::io
