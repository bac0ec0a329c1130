// SPDX-License-Identifier: MIT
// NumPy's .npz: a zip archive with one "<key>.npy" member per array, written by np.savez (stored,
// method 0) or np.savez_compressed (deflate, method 8). NumPy opens every member with
// force_zip64=True, so the local headers carry sizes 0xFFFFFFFF and the real ones in a ZIP64
// extra field; the reader takes sizes from the central directory (resolving ZIP64 extras there
// too) and checks every member's CRC-32. PointDSC's descriptor caches are .npz files
// (data/datasets/descriptor_cache.hpp).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gmf/io/npy.hpp"

namespace gmf::io {

struct NpzArchive {
    std::string name;               // the file, for messages
    std::vector<std::string> keys;  // archive order, without the ".npy" suffix
    std::map<std::string, NpyArray> arrays;  // each array's name is "<file>:<key>"

    bool contains(const std::string& key) const { return arrays.count(key) != 0; }
    // Throws FormatError naming the file and the key, and listing the keys that are there.
    const NpyArray& at(const std::string& key) const;
};

// Members whose name does not end in ".npy" (np.load returns those as raw bytes) and directory
// entries are skipped. Errors (FormatError naming the file): not a zip, truncated archive or
// member, multi-disk archive, encrypted member, compression method other than 0 / 8, CRC-32
// mismatch, a member whose sizes contradict its data, duplicate keys, and any .npy error of
// parse_npy (named "<file>:<member>").
NpzArchive parse_npz(std::string_view bytes, const std::string& name);
NpzArchive read_npz(const std::filesystem::path& path);

// An uncompressed (np.savez-style, method 0) archive holding "<key>.npy" per array, in the given
// order, with a fixed 1980-01-01 timestamp so the same arrays give the same bytes. NumPy's
// np.load reads it. Throws InvalidArgument for an empty or duplicate key, a key with '/' or '\',
// or a member too large for a non-ZIP64 archive (4 GiB).
std::string format_npz(const std::vector<std::pair<std::string, NpyArray>>& arrays);
// Atomic (io::write_file_atomic).
void write_npz(const std::filesystem::path& path,
               const std::vector<std::pair<std::string, NpyArray>>& arrays);

}  // namespace gmf::io
