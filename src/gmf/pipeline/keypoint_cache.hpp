// SPDX-License-Identifier: MIT
// FPFH keypoints of fragments, computed once per (file, FPFH options) and shared by every
// evaluate_dataset call that is handed the same cache. An experiment scores one benchmark with
// RANSAC and several learned models; without this each call recomputed every fragment's FPFH,
// which cost more than the models themselves.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "gmf/geometry/fpfh.hpp"

namespace gmf::pipeline {

class KeypointCache {
   public:
    // The keypoints of the cloud in `path` under `options`; reads and computes them on the first
    // call. A file whose size or modification time changed since is recomputed. Errors of the
    // reader (IoError, FormatError naming the file) pass through and nothing is cached.
    std::shared_ptr<const geometry::Keypoints> get(const std::filesystem::path& path,
                                                   const geometry::FPFHOptions& options);

    std::size_t size() const;
    std::size_t computed() const { return computed_; }  // how many get() calls had to compute
    void clear();

   private:
    struct Entry {
        std::uintmax_t file_size = 0;
        std::filesystem::file_time_type mtime;
        std::shared_ptr<const geometry::Keypoints> keypoints;
    };
    mutable std::mutex mutex_;
    std::map<std::string, Entry> entries_;
    std::size_t computed_ = 0;
};

}  // namespace gmf::pipeline
