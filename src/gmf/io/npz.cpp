// SPDX-License-Identifier: MIT
#include "gmf/io/npz.hpp"

#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <set>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"

namespace gmf::io {

namespace {

// Zip record signatures and sizes (PKWARE APPNOTE 6.3, sections 4.3.7 - 4.3.16).
constexpr std::uint32_t kLocalSig = 0x04034b50;
constexpr std::uint32_t kCentralSig = 0x02014b50;
constexpr std::uint32_t kEocdSig = 0x06054b50;
constexpr std::uint32_t kZip64LocatorSig = 0x07064b50;
constexpr std::uint32_t kZip64EocdSig = 0x06064b50;
constexpr std::size_t kLocalSize = 30;
constexpr std::size_t kCentralSize = 46;
constexpr std::size_t kEocdSize = 22;
constexpr std::size_t kZip64LocatorSize = 20;
constexpr std::size_t kZip64EocdSize = 56;
constexpr std::uint16_t kZip64ExtraId = 0x0001;
// Deflate cannot expand data by more than ~1032:1; a larger claim is corrupt, and refusing it
// before allocating keeps a forged size from costing gigabytes.
constexpr std::uint64_t kMaxDeflateRatio = 1032;

[[noreturn]] void fail(const std::string& name, const std::string& what) {
    throw FormatError(name + ": " + what);
}

class Reader {
   public:
    Reader(std::string_view b, const std::string& name) : b_(b), name_(name) {}
    std::size_t size() const { return b_.size(); }
    bool fits(std::uint64_t off, std::uint64_t len) const {
        return off <= b_.size() && len <= b_.size() - off;
    }
    void need(std::uint64_t off, std::uint64_t len, const std::string& what) const {
        if (!fits(off, len)) {
            fail(name_, "truncated zip archive: " + what + " at offset " + std::to_string(off) +
                            " (+" + std::to_string(len) + " bytes) lies past the end (" +
                            std::to_string(b_.size()) + " bytes)");
        }
    }
    std::uint64_t le(std::uint64_t off, int n) const {
        std::uint64_t v = 0;
        for (int k = 0; k < n; ++k) v |= std::uint64_t(static_cast<unsigned char>(b_[off + k])) << (8 * k);
        return v;
    }
    std::uint16_t u16(std::uint64_t off) const { return std::uint16_t(le(off, 2)); }
    std::uint32_t u32(std::uint64_t off) const { return std::uint32_t(le(off, 4)); }
    std::uint64_t u64(std::uint64_t off) const { return le(off, 8); }
    std::string_view view(std::uint64_t off, std::uint64_t len) const { return b_.substr(off, len); }

   private:
    std::string_view b_;
    const std::string& name_;
};

struct Entry {
    std::string member;
    std::uint16_t flags = 0, method = 0;
    std::uint32_t crc = 0;
    std::uint64_t csize = 0, usize = 0, local_offset = 0;
};

// Replaces the 0xFFFFFFFF fields of a central-directory entry by the 64-bit values of its ZIP64
// extra field, which holds only the fields that overflowed, in this order.
void apply_zip64_extra(const Reader& r, std::uint64_t off, std::uint64_t len, Entry* e,
                       bool disk_overflow, const std::string& name) {
    const bool need_u = e->usize == 0xFFFFFFFFu, need_c = e->csize == 0xFFFFFFFFu,
               need_o = e->local_offset == 0xFFFFFFFFu;
    std::uint64_t p = off;
    const std::uint64_t end = off + len;
    while (p + 4 <= end) {
        const std::uint16_t id = r.u16(p), sz = r.u16(p + 2);
        if (p + 4 + sz > end) fail(name, e->member + ": extra field runs past its entry");
        if (id == kZip64ExtraId) {
            std::uint64_t q = p + 4;
            const std::uint64_t qend = q + sz;
            const auto take = [&](std::uint64_t* v, const char* what) {
                if (q + 8 > qend) {
                    fail(name, e->member + ": ZIP64 extra field lacks the 64-bit " +
                                   std::string(what));
                }
                *v = r.u64(q);
                q += 8;
            };
            if (need_u) take(&e->usize, "uncompressed size");
            if (need_c) take(&e->csize, "compressed size");
            if (need_o) take(&e->local_offset, "local header offset");
            (void)disk_overflow;  // the disk number (4 bytes) follows; multi-disk is refused anyway
            return;
        }
        p += 4 + sz;
    }
    if (need_u || need_c || need_o) {
        fail(name, e->member + ": sizes are 0xFFFFFFFF but there is no ZIP64 extra field");
    }
}

std::string inflate_raw(std::string_view in, std::uint64_t usize, const std::string& what) {
    std::string out(usize, '\0');
    z_stream zs{};
    if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) fail(what, "zlib inflateInit2 failed");
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
    zs.next_out = reinterpret_cast<Bytef*>(out.data());
    std::uint64_t in_left = in.size(), out_left = usize;
    int rc = Z_OK;
    // avail_in / avail_out are 32-bit: feed in chunks so members above 4 GiB work too.
    constexpr std::uint64_t kChunk = 1u << 30;
    for (;;) {
        if (zs.avail_in == 0 && in_left > 0) {
            zs.avail_in = uInt(std::min(in_left, kChunk));
            in_left -= zs.avail_in;
        }
        if (zs.avail_out == 0 && out_left > 0) {
            zs.avail_out = uInt(std::min(out_left, kChunk));
            out_left -= zs.avail_out;
        }
        const uInt before_in = zs.avail_in, before_out = zs.avail_out;
        rc = inflate(&zs, Z_NO_FLUSH);
        if (rc == Z_STREAM_END) break;
        if (rc != Z_OK && rc != Z_BUF_ERROR) break;
        if (zs.avail_in == before_in && zs.avail_out == before_out) break;  // no progress
    }
    const std::uint64_t produced = zs.total_out;
    const bool input_done = zs.avail_in == 0 && in_left == 0;
    const char* msg = zs.msg;
    inflateEnd(&zs);
    if (rc == Z_DATA_ERROR || rc == Z_STREAM_ERROR || rc == Z_MEM_ERROR || rc == Z_NEED_DICT) {
        fail(what, std::string("corrupt deflate data (zlib: ") + (msg ? msg : "error") + ")");
    }
    if (rc != Z_STREAM_END) {
        if (produced == usize && out_left == 0) {
            fail(what, "deflate data decompresses to more than the declared " +
                           std::to_string(usize) + " bytes");
        }
        fail(what, "truncated deflate data (" + std::to_string(produced) + " of " +
                       std::to_string(usize) + " bytes decompressed)");
    }
    if (produced != usize) {
        fail(what, "deflate data decompresses to " + std::to_string(produced) +
                       " bytes, the directory says " + std::to_string(usize));
    }
    if (!input_done) fail(what, "bytes after the end of the deflate stream");
    return out;
}

std::string list_keys(const std::vector<std::string>& keys) {
    if (keys.empty()) return "none";
    std::string s;
    for (const auto& k : keys) s += (s.empty() ? "" : ", ") + k;
    return s;
}

void put(std::string* s, std::uint64_t v, int n) {
    for (int k = 0; k < n; ++k) *s += char((v >> (8 * k)) & 0xFF);
}

}  // namespace

const NpyArray& NpzArchive::at(const std::string& key) const {
    const auto it = arrays.find(key);
    if (it == arrays.end()) {
        throw FormatError(name + ": no array '" + key + "' (the archive holds: " +
                          list_keys(keys) + ")");
    }
    return it->second;
}

NpzArchive parse_npz(std::string_view bytes, const std::string& name) {
    const Reader r(bytes, name);
    NpzArchive out;
    out.name = name;
    if (bytes.size() >= 6 && bytes.substr(0, 6) == std::string_view("\x93NUMPY", 6)) {
        fail(name, "not a zip archive: this is a single .npy file (read it with read_npy)");
    }
    const bool zip_magic = bytes.size() >= 4 && r.u32(0) == kLocalSig;
    const bool empty_zip = bytes.size() >= 4 && r.u32(0) == kEocdSig;
    if (!zip_magic && !empty_zip) fail(name, "not a zip archive (no PK\\3\\4 signature)");

    // End of central directory: the last 22 bytes unless there is an archive comment (NumPy
    // writes none, but a re-zipped file may have one), so search backwards for a record whose
    // comment length reaches exactly to the end of the file.
    std::uint64_t eocd = std::numeric_limits<std::uint64_t>::max();
    if (bytes.size() >= kEocdSize) {
        const std::uint64_t lowest = bytes.size() > kEocdSize + 0xFFFF ? bytes.size() - kEocdSize - 0xFFFF : 0;
        for (std::uint64_t p = bytes.size() - kEocdSize + 1; p-- > lowest;) {
            if (r.u32(p) == kEocdSig && p + kEocdSize + r.u16(p + 20) == bytes.size()) {
                eocd = p;
                break;
            }
        }
    }
    if (eocd == std::numeric_limits<std::uint64_t>::max()) {
        fail(name, "truncated zip archive: no end-of-central-directory record");
    }
    std::uint64_t disk = r.u16(eocd + 4), cd_disk = r.u16(eocd + 6);
    std::uint64_t entries_disk = r.u16(eocd + 8), entries = r.u16(eocd + 10);
    std::uint64_t cd_size = r.u32(eocd + 12), cd_offset = r.u32(eocd + 16);
    const bool overflowed = entries == 0xFFFF || entries_disk == 0xFFFF || cd_size == 0xFFFFFFFFu ||
                            cd_offset == 0xFFFFFFFFu || disk == 0xFFFF || cd_disk == 0xFFFF;
    if (eocd >= kZip64LocatorSize && r.u32(eocd - kZip64LocatorSize) == kZip64LocatorSig) {
        const std::uint64_t loc = eocd - kZip64LocatorSize;
        const std::uint64_t z = r.u64(loc + 8);
        r.need(z, kZip64EocdSize, "ZIP64 end-of-central-directory record");
        if (r.u32(z) != kZip64EocdSig) fail(name, "ZIP64 locator points at no ZIP64 record");
        disk = r.u32(z + 16);
        cd_disk = r.u32(z + 20);
        entries_disk = r.u64(z + 24);
        entries = r.u64(z + 32);
        cd_size = r.u64(z + 40);
        cd_offset = r.u64(z + 48);
    } else if (overflowed) {
        fail(name, "end-of-central-directory fields are 0xFFFF.. but there is no ZIP64 record");
    }
    if (disk != 0 || cd_disk != 0 || entries_disk != entries) {
        fail(name, "multi-disk (split) zip archives are not supported");
    }
    r.need(cd_offset, cd_size, "central directory");
    if (entries > cd_size / kCentralSize) {
        fail(name, "central directory of " + std::to_string(cd_size) + " bytes cannot hold " +
                       std::to_string(entries) + " entries");
    }

    std::set<std::string> seen;
    std::uint64_t p = cd_offset;
    const std::uint64_t cd_end = cd_offset + cd_size;
    for (std::uint64_t k = 0; k < entries; ++k) {
        if (p + kCentralSize > cd_end) fail(name, "truncated central directory (entry " + std::to_string(k) + ")");
        if (r.u32(p) != kCentralSig) {
            fail(name, "central directory entry " + std::to_string(k) + " has a bad signature");
        }
        Entry e;
        e.flags = r.u16(p + 8);
        e.method = r.u16(p + 10);
        e.crc = r.u32(p + 16);
        e.csize = r.u32(p + 20);
        e.usize = r.u32(p + 24);
        const std::uint16_t name_len = r.u16(p + 28), extra_len = r.u16(p + 30),
                            comment_len = r.u16(p + 32), disk_start = r.u16(p + 34);
        e.local_offset = r.u32(p + 42);
        if (p + kCentralSize + name_len + extra_len + comment_len > cd_end) {
            fail(name, "truncated central directory (entry " + std::to_string(k) + ")");
        }
        e.member = std::string(r.view(p + kCentralSize, name_len));
        apply_zip64_extra(r, p + kCentralSize + name_len, extra_len, &e, disk_start == 0xFFFF, name);
        p += kCentralSize + name_len + extra_len + comment_len;

        const std::string what = name + ":" + e.member;
        if (e.member.empty() || e.member.back() == '/') continue;  // directory entry
        if (e.member.size() < 4 || e.member.compare(e.member.size() - 4, 4, ".npy") != 0) continue;
        if (e.flags & 0x1) fail(what, "encrypted zip members are not supported");
        if (e.method != 0 && e.method != 8) {
            fail(what, "unsupported compression method " + std::to_string(e.method) +
                           " (only 0 = stored, np.savez, and 8 = deflate, np.savez_compressed)");
        }
        // Local header: only its name and extra lengths matter (its sizes are 0xFFFFFFFF in
        // NumPy's files, or zero with a data descriptor when bit 3 is set).
        r.need(e.local_offset, kLocalSize, "local header of " + e.member);
        if (r.u32(e.local_offset) != kLocalSig) fail(what, "local header has a bad signature");
        const std::uint16_t lname = r.u16(e.local_offset + 26), lextra = r.u16(e.local_offset + 28);
        r.need(e.local_offset + kLocalSize, std::uint64_t(lname) + lextra, "local header of " + e.member);
        if (r.view(e.local_offset + kLocalSize, lname) != e.member) {
            fail(what, "local header names a different member '" +
                           std::string(r.view(e.local_offset + kLocalSize, lname)) + "'");
        }
        const std::uint64_t data_off = e.local_offset + kLocalSize + lname + lextra;
        r.need(data_off, e.csize, "data of " + e.member);
        const std::string_view raw = r.view(data_off, e.csize);

        std::string stored;
        std::string_view content;
        if (e.method == 0) {
            if (e.usize != e.csize) {
                fail(what, "stored member with compressed size " + std::to_string(e.csize) +
                               " != uncompressed size " + std::to_string(e.usize));
            }
            content = raw;
        } else {
            if (e.usize > e.csize * kMaxDeflateRatio + 1024) {
                fail(what, "declared size " + std::to_string(e.usize) + " is impossible for " +
                               std::to_string(e.csize) + " bytes of deflate data");
            }
            stored = inflate_raw(raw, e.usize, what);
            content = stored;
        }
        // crc32_z takes a size_t length, so large members need no chunking.
        const auto crc = std::uint32_t(
            crc32_z(0L, reinterpret_cast<const Bytef*>(content.data()), content.size()));
        if (crc != e.crc) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "CRC-32 mismatch (stored %08x, computed %08x)", e.crc, crc);
            fail(what, buf);
        }
        const std::string key = e.member.substr(0, e.member.size() - 4);
        if (!seen.insert(key).second) fail(name, "duplicate array '" + key + "'");
        out.keys.push_back(key);
        out.arrays.emplace(key, parse_npy(content, what));
    }
    return out;
}

NpzArchive read_npz(const std::filesystem::path& path) {
    return parse_npz(MappedFile(path).bytes(), path.string());
}

std::string format_npz(const std::vector<std::pair<std::string, NpyArray>>& arrays) {
    constexpr std::uint16_t kVersion = 20;        // 2.0: deflate-era features, no ZIP64
    constexpr std::uint16_t kDosDate = (1 << 5) | 1;  // 1980-01-01, the earliest DOS date
    std::string body, central;
    std::set<std::string> seen;
    for (const auto& [key, array] : arrays) {
        if (key.empty() || key.find_first_of("/\\") != std::string::npos) {
            throw InvalidArgument("format_npz: bad array name '" + key + "'");
        }
        if (!seen.insert(key).second) {
            throw InvalidArgument("format_npz: duplicate array name '" + key + "'");
        }
        const std::string member = key + ".npy";
        const std::string npy = format_npy(array);
        if (npy.size() >= 0xFFFFFFFFu || body.size() >= 0xFFFFFFFFu || member.size() > 0xFFFF) {
            throw InvalidArgument("format_npz: array '" + key +
                                  "' would need a ZIP64 archive (over 4 GiB), which is not written");
        }
        const auto crc = std::uint32_t(
            crc32_z(0L, reinterpret_cast<const Bytef*>(npy.data()), npy.size()));
        const std::uint64_t offset = body.size();
        // Local header.
        put(&body, kLocalSig, 4);
        put(&body, kVersion, 2);
        put(&body, 0, 2);  // flags
        put(&body, 0, 2);  // method: stored
        put(&body, 0, 2);  // time 00:00:00
        put(&body, kDosDate, 2);
        put(&body, crc, 4);
        put(&body, npy.size(), 4);
        put(&body, npy.size(), 4);
        put(&body, member.size(), 2);
        put(&body, 0, 2);  // extra length
        body += member;
        body += npy;
        // Central directory entry.
        put(&central, kCentralSig, 4);
        put(&central, (3u << 8) | kVersion, 2);  // made by: Unix, so the mode below is honoured
        put(&central, kVersion, 2);
        put(&central, 0, 2);
        put(&central, 0, 2);
        put(&central, 0, 2);
        put(&central, kDosDate, 2);
        put(&central, crc, 4);
        put(&central, npy.size(), 4);
        put(&central, npy.size(), 4);
        put(&central, member.size(), 2);
        put(&central, 0, 2);  // extra
        put(&central, 0, 2);  // comment
        put(&central, 0, 2);  // disk
        put(&central, 0, 2);  // internal attributes
        put(&central, std::uint64_t(0100644) << 16, 4);  // regular file, rw-r--r--
        put(&central, offset, 4);
        central += member;
    }
    if (arrays.size() > 0xFFFF || body.size() + central.size() >= 0xFFFFFFFFu) {
        throw InvalidArgument("format_npz: archive would need ZIP64 (over 65535 arrays or 4 GiB)");
    }
    const std::uint64_t cd_offset = body.size();
    body += central;
    put(&body, kEocdSig, 4);
    put(&body, 0, 2);
    put(&body, 0, 2);
    put(&body, arrays.size(), 2);
    put(&body, arrays.size(), 2);
    put(&body, central.size(), 4);
    put(&body, cd_offset, 4);
    put(&body, 0, 2);
    return body;
}

void write_npz(const std::filesystem::path& path,
               const std::vector<std::pair<std::string, NpyArray>>& arrays) {
    write_file_atomic(path, format_npz(arrays));
}

}  // namespace gmf::io
