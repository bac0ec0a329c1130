// SPDX-License-Identifier: MIT
#include "gmf/io/npz.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <utility>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;
using Arrays = std::vector<std::pair<std::string, NpyArray>>;

std::filesystem::path fixture(const std::string& name) {
    return std::filesystem::path(GMF_SOURCE_DIR) / "tests" / "fixtures" / "npz" / name;
}

std::vector<double> arange(int n, double scale = 1.0) {
    std::vector<double> v(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) v[std::size_t(i)] = i * scale;
    return v;
}

// Bitwise CRC-32 (polynomial 0xEDB88320), independent of the zlib the reader uses.
std::uint32_t crc32_ref(const std::string& s) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (unsigned char b : s) {
        c ^= b;
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

void put(std::string* s, std::uint64_t v, int n) {
    for (int k = 0; k < n; ++k) *s += char((v >> (8 * k)) & 0xFF);
}
std::uint64_t get(const std::string& s, std::size_t off, int n) {
    std::uint64_t v = 0;
    for (int k = 0; k < n; ++k) v |= std::uint64_t(static_cast<unsigned char>(s[off + k])) << (8 * k);
    return v;
}
void set(std::string* s, std::size_t off, std::uint64_t v, int n) {
    for (int k = 0; k < n; ++k) (*s)[off + k] = char((v >> (8 * k)) & 0xFF);
}

// A stored zip written byte by byte, with the ZIP64 variants NumPy / Python produce: local sizes
// 0xFFFFFFFF with a ZIP64 extra (older Pythons, force_zip64), central sizes and offset
// 0xFFFFFFFF with a ZIP64 extra, and a ZIP64 end record whose 32-bit twin holds 0xFFFF...
struct ZipSpec {
    bool local_ffff = false;
    bool central_zip64 = false;
    bool zip64_end = false;
};
// Little-endian fields {value, bytes} in a record's order (PKWARE APPNOTE 6.3, 4.3.7 - 4.3.16).
void put_fields(std::string* s, std::initializer_list<std::pair<std::uint64_t, int>> fields) {
    for (const auto& [value, bytes] : fields) put(s, value, bytes);
}

std::string build_zip(const std::vector<std::pair<std::string, std::string>>& members, ZipSpec z) {
    std::string body, cd;
    for (const auto& [name, data] : members) {
        const std::uint64_t off = body.size();
        const std::uint32_t crc = crc32_ref(data);
        const std::uint64_t local_size = z.local_ffff ? 0xFFFFFFFFu : data.size();
        // Local header: signature, version needed, flags, method (stored), time + date, CRC,
        // sizes, name and extra lengths.
        put_fields(&body, {{0x04034b50, 4}, {45, 2}, {0, 2}, {0, 2}, {0, 4}, {crc, 4},
                           {local_size, 4}, {local_size, 4}, {name.size(), 2},
                           {z.local_ffff ? 20 : 0, 2}});
        body += name;
        if (z.local_ffff) put_fields(&body, {{1, 2}, {16, 2}, {data.size(), 8}, {data.size(), 8}});
        body += data;
        // Central entry: as the local header with "version made by" first, then comment length,
        // disk, internal and external attributes, and the local header's offset.
        const std::uint64_t central_size = z.central_zip64 ? 0xFFFFFFFFu : data.size();
        put_fields(&cd, {{0x02014b50, 4}, {45, 2}, {45, 2}, {0, 2}, {0, 2}, {0, 4}, {crc, 4},
                         {central_size, 4}, {central_size, 4}, {name.size(), 2},
                         {z.central_zip64 ? 28 : 0, 2}, {0, 2}, {0, 2}, {0, 2}, {0, 4},
                         {z.central_zip64 ? 0xFFFFFFFFu : off, 4}});
        cd += name;
        if (z.central_zip64) {
            // uncompressed, compressed, offset: the APPNOTE order
            put_fields(&cd, {{1, 2}, {24, 2}, {data.size(), 8}, {data.size(), 8}, {off, 8}});
        }
    }
    const std::uint64_t cd_off = body.size();
    body += cd;
    if (z.zip64_end) {
        const std::uint64_t rec = body.size();
        put_fields(&body, {{0x06064b50, 4}, {44, 8}, {45, 2}, {45, 2}, {0, 4}, {0, 4},
                           {members.size(), 8}, {members.size(), 8}, {cd.size(), 8},
                           {cd_off, 8}});
        put_fields(&body, {{0x07064b50, 4}, {0, 4}, {rec, 8}, {1, 4}});  // the locator
    }
    const std::uint64_t count = z.zip64_end ? 0xFFFF : members.size();
    put_fields(&body, {{0x06054b50, 4}, {0, 4}, {count, 2}, {count, 2},
                       {z.zip64_end ? 0xFFFFFFFFu : cd.size(), 4},
                       {z.zip64_end ? 0xFFFFFFFFu : cd_off, 4}, {0, 2}});
    return body;
}

// Offset of the first central-directory entry of an archive without ZIP64 end records.
std::size_t central_offset(const std::string& zip) { return std::size_t(get(zip, zip.size() - 6, 4)); }

TEST(Npz, NumpySavezStored) {
    const NpzArchive z = read_npz(fixture("savez_stored.npz"));
    EXPECT_EQ(z.keys, (std::vector<std::string>{"points", "feature", "idx"}));
    const Eigen::MatrixXf p = z.at("points").to_matrix_f(3);
    ASSERT_EQ(p.rows(), 4);
    for (int i = 0; i < 12; ++i) EXPECT_EQ(p(i / 3, i % 3), float(i));
    EXPECT_EQ(z.at("feature").to_doubles(), arange(8, 0.5));
    EXPECT_EQ(z.at("idx").dtype, NpyDtype::Int64);
    EXPECT_EQ(z.at("idx").to_int64s(), (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
    EXPECT_EQ(z.at("points").name, fixture("savez_stored.npz").string() + ":points.npy");
}

TEST(Npz, NumpySavezCompressedAndStreamed) {
    const NpzArchive z = read_npz(fixture("savez_compressed.npz"));
    EXPECT_EQ(z.keys, (std::vector<std::string>{"points", "feature", "idx", "mask", "big"}));
    EXPECT_EQ(z.at("points").to_doubles(), arange(12));
    EXPECT_EQ(z.at("feature").to_doubles(), arange(8, 0.5));
    EXPECT_EQ(z.at("idx").to_int64s(), (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
    EXPECT_EQ(z.at("mask").to_int64s(), (std::vector<std::int64_t>{1, 0, 1}));
    EXPECT_EQ(z.at("big").to_doubles(), arange(300, 0.25));  // 2528 bytes, deflated to ~500

    // Written to a non-seekable stream: zero local sizes, flag bit 3, a data descriptor.
    const NpzArchive s = read_npz(fixture("savez_streamed.npz"));
    EXPECT_EQ(s.keys, (std::vector<std::string>{"a"}));
    EXPECT_EQ(s.at("a").to_matrix_d(3), (Eigen::MatrixXd(2, 3) << 0, 1, 2, 3, 4, 5).finished());
}

TEST(Npz, WriterRoundTripIsDeterministic) {
    Eigen::MatrixXf pts(6, 3);
    for (int i = 0; i < 18; ++i) pts(i / 3, i % 3) = 0.1f * float(i) - 0.7f;
    const Arrays arrays = {
        {"xyz", NpyArray::from_matrix(pts)},
        {"feature", NpyArray::from_values({6, 2}, std::vector<float>(12, 0.25f))},
        {"T", NpyArray::from_matrix(Eigen::MatrixXd(Eigen::Matrix4d::Identity()))},
        {"scalar", NpyArray::from_values({}, std::vector<double>{2.5})},
        {"empty", NpyArray::from_values({0, 32}, std::vector<float>{})},
    };
    const std::string bytes = format_npz(arrays);
    EXPECT_EQ(format_npz(arrays), bytes);  // fixed timestamps: same arrays, same bytes
    const NpzArchive z = parse_npz(bytes, "mem.npz");
    EXPECT_EQ(z.keys, (std::vector<std::string>{"xyz", "feature", "T", "scalar", "empty"}));
    EXPECT_EQ(z.at("xyz").to_matrix_f(3), pts);
    EXPECT_EQ(z.at("feature").to_doubles(), std::vector<double>(12, 0.25));
    EXPECT_EQ(z.at("T").to_matrix_d(4), Eigen::MatrixXd(Eigen::Matrix4d::Identity()));
    EXPECT_EQ(z.at("scalar").scalar(), 2.5);
    EXPECT_EQ(z.at("empty").shape, (std::vector<std::size_t>{0, 32}));
    // The CRC our writer stores is the reference CRC of the member.
    const std::size_t cd = central_offset(bytes);
    const std::string member = format_npy(arrays[0].second);
    EXPECT_EQ(get(bytes, cd + 16, 4), crc32_ref(member));

    const auto dir = gmf::test::scratch_dir();
    write_npz(dir / "a.npz", arrays);
    EXPECT_EQ(read_file(dir / "a.npz"), bytes);
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);  // no temp file left

    EXPECT_THROW(format_npz({{"a", arrays[0].second}, {"a", arrays[1].second}}), InvalidArgument);
    EXPECT_THROW(format_npz({{"x/y", arrays[0].second}}), InvalidArgument);
    EXPECT_EQ(parse_npz(format_npz({}), "empty.npz").keys.size(), 0u);
}

TEST(Npz, Zip64Variants) {
    const std::string a = format_npy(NpyArray::from_values({3}, std::vector<double>{1.5, 2.5, 3.5}));
    const std::string b = format_npy(NpyArray::from_values({2}, std::vector<std::int32_t>{-7, 9}));
    for (const ZipSpec spec : {ZipSpec{true, false, false}, ZipSpec{false, true, false},
                               ZipSpec{false, false, true}, ZipSpec{true, true, true}}) {
        const NpzArchive z = parse_npz(build_zip({{"a.npy", a}, {"b.npy", b}}, spec), "z64.npz");
        EXPECT_EQ(z.at("a").to_doubles(), (std::vector<double>{1.5, 2.5, 3.5}));
        EXPECT_EQ(z.at("b").to_int64s(), (std::vector<std::int64_t>{-7, 9}));
    }
    // Members that are not .npy and directories are skipped, not refused.
    const NpzArchive z = parse_npz(build_zip({{"dir/", ""}, {"notes.txt", "hi"}, {"a.npy", a}}, {}), "m.npz");
    EXPECT_EQ(z.keys, (std::vector<std::string>{"a"}));
    // An archive comment after the end record.
    std::string commented = build_zip({{"a.npy", a}}, {});
    set(&commented, commented.size() - 2, 5, 2);
    commented += "hello";
    EXPECT_EQ(parse_npz(commented, "c.npz").at("a").size(), 3u);
}

TEST(Npz, ErrorsNameTheFile) {
    const Arrays arrays = {{"points", NpyArray::from_values({2, 3}, std::vector<float>(6, 1.0f))},
                           {"feature", NpyArray::from_values({2, 4}, std::vector<float>(8, 2.0f))}};
    const std::string good = format_npz(arrays);
    const auto expect_format = [](const std::string& bytes, const std::vector<std::string>& parts) {
        std::vector<std::string> all = parts;
        all.push_back("bad.npz");
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_npz(bytes, "bad.npz"); }, all));
    };
    expect_format("hello, this is text", {"not a zip archive"});
    expect_format(format_npy(arrays[0].second), {"not a zip archive", "single .npy"});
    expect_format("", {"not a zip archive"});
    // Every strict prefix of the archive is refused with a FormatError (none crashes or passes).
    for (std::size_t n = 0; n < good.size(); ++n) {
        EXPECT_THROW(parse_npz(good.substr(0, n), "cut.npz"), FormatError) << n;
    }
    expect_format(good.substr(0, good.size() - 1), {"truncated zip archive", "end-of-central-directory"});
    std::string cut_cd = good;  // central directory said to start past the end
    set(&cut_cd, cut_cd.size() - 6, good.size() + 100, 4);
    expect_format(cut_cd, {"truncated zip archive", "central directory"});

    const std::size_t cd = central_offset(good);
    std::string flipped = good;
    flipped[170] = char(flipped[170] ^ 0x40);  // a float of the first member (40 + 128 + 2)
    expect_format(flipped, {"bad.npz:points.npy", "CRC-32 mismatch"});
    std::string encrypted = good;
    set(&encrypted, cd + 8, 1, 2);
    expect_format(encrypted, {"bad.npz:points.npy", "encrypted"});
    std::string bz = good;
    set(&bz, cd + 10, 12, 2);
    expect_format(bz, {"bad.npz:points.npy", "unsupported compression method 12"});
    std::string bomb = good;
    set(&bomb, cd + 10, 8, 2);
    set(&bomb, cd + 24, 0xFFFFFFF0u, 4);
    expect_format(bomb, {"declared size 4294967280 is impossible"});
    std::string no_extra = good;
    set(&no_extra, cd + 20, 0xFFFFFFFFu, 4);
    expect_format(no_extra, {"0xFFFFFFFF but there is no ZIP64 extra"});
    std::string moved = good;
    set(&moved, cd + 42, 7, 4);
    expect_format(moved, {"local header has a bad signature"});
    std::string dup = build_zip({{"a.npy", format_npy(arrays[0].second)}, {"a.npy", format_npy(arrays[0].second)}}, {});
    expect_format(dup, {"duplicate array 'a'"});
    // A member that is not a valid .npy: the message names the member.
    expect_format(build_zip({{"x.npy", "\x93NUMPY\x01"}}, {}), {"bad.npz:x.npy", "truncated .npy header"});

    // A real bzip2 member (zipfile.ZIP_BZIP2), which NumPy reads but gmf does not.
    const std::string bzip = fixture("bzip2_member.npz").string();
    EXPECT_TRUE(throws_with<FormatError>([&] { read_npz(bzip); },
                                         {bzip + ":a.npy", "unsupported compression method 12"}));
    // Missing key: the message lists the keys that are there.
    const NpzArchive z = parse_npz(good, "cache.npz");
    EXPECT_TRUE(throws_with<FormatError>([&] { z.at("xyz"); },
                                         {"cache.npz", "no array 'xyz'", "holds: points, feature"}));
    EXPECT_THROW(read_npz(fixture("no_such_file.npz")), IoError);
}

TEST(Npz, CorruptDeflateIsRefused) {
    std::string z = read_file(fixture("savez_compressed.npz"));
    // Damage the middle of the first member's deflate stream (it starts after the 30-byte local
    // header, the name and the 20-byte ZIP64 extra).
    const std::size_t data = 30 + std::size_t(get(z, 26, 2)) + std::size_t(get(z, 28, 2));
    for (std::size_t k = 0; k < 8; ++k) z[data + 10 + k] = char(0xFF);
    EXPECT_TRUE(throws_with<FormatError>([&] { parse_npz(z, "bad.npz"); }, {"bad.npz:points.npy"}));
}

}  // namespace
}  // namespace gmf::io
