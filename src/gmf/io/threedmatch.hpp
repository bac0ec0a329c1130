// SPDX-License-Identifier: MIT
// 3DMatch / 3DLoMatch benchmark metadata (spec §6): gt.log, gt.info and gt_overlap.log.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace gmf::io {

// gt.log: a line "i j n" (n = number of fragments in the scene), then 4 lines of 4 numbers: T
// maps cloud_bin_j into the frame of cloud_bin_i (p_i = T p_j).
struct GtLogEntry {
    int i = 0;
    int j = 0;
    int n = 0;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
};

// gt.info: "i j n", then 6 lines of 6 numbers (the 6x6 information matrix of the pair).
struct GtInfoEntry {
    int i = 0;
    int j = 0;
    int n = 0;
    Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Zero();
};

// gt_overlap.log: "i,j,overlap" (or whitespace-separated) per line, overlap in [0, 1].
struct OverlapEntry {
    int i = 0;
    int j = 0;
    double overlap = 0.0;
};

// Errors name the file and the line: a header that is not three non-negative integers, a
// matrix row with the wrong number of values (e.g. a 3-row matrix, whose next line is the
// following header), non-finite values, a file that ends inside a block.
std::vector<GtLogEntry> read_gt_log(const std::filesystem::path& path);
std::vector<GtLogEntry> parse_gt_log(std::string_view text, const std::string& name);
std::vector<GtInfoEntry> read_gt_info(const std::filesystem::path& path);
std::vector<GtInfoEntry> parse_gt_info(std::string_view text, const std::string& name);
std::vector<OverlapEntry> read_gt_overlap(const std::filesystem::path& path);
std::vector<OverlapEntry> parse_gt_overlap(std::string_view text, const std::string& name);

// Atomic writers in the benchmark's layout (tab-separated headers, one matrix row per line,
// values printed so that they read back exactly; overlap as "i,j,overlap").
void write_gt_log(const std::filesystem::path& path, const std::vector<GtLogEntry>& entries);
void write_gt_info(const std::filesystem::path& path, const std::vector<GtInfoEntry>& entries);
void write_gt_overlap(const std::filesystem::path& path, const std::vector<OverlapEntry>& entries);

}  // namespace gmf::io
