// SPDX-License-Identifier: MIT
#include "gmf/pipeline/keypoint_cache.hpp"

#include <cstdio>

#include "gmf/io/point_cloud_io.hpp"

namespace gmf::pipeline {

namespace {

// Every field of FPFHOptions takes part: two option sets that differ anywhere are two entries.
std::string keypoint_key(const std::filesystem::path& path, const geometry::FPFHOptions& o) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "|%.17g|%.17g|%d|%.17g|%d|%d", o.voxel_size, o.normal_radius,
                  o.normal_max_nn, o.feature_radius, o.feature_max_nn, o.l2_normalize ? 1 : 0);
    return std::filesystem::absolute(path).lexically_normal().string() + buf;
}

}  // namespace

std::shared_ptr<const geometry::Keypoints> KeypointCache::get(const std::filesystem::path& path,
                                                              const geometry::FPFHOptions& options) {
    options.validate();
    const std::string key = keypoint_key(path, options);
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    const auto mtime = ec ? std::filesystem::file_time_type() : std::filesystem::last_write_time(path, ec);
    {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = entries_.find(key);
        if (it != entries_.end() && !ec && it->second.file_size == size && it->second.mtime == mtime) {
            return it->second.keypoints;
        }
    }
    // Computed outside the lock: the reader reports a missing or corrupt file with its name.
    auto kp = std::make_shared<const geometry::Keypoints>(
        geometry::fpfh_keypoints(io::read_point_cloud(path), options));
    std::lock_guard<std::mutex> lock(mutex_);
    entries_[key] = Entry{size, mtime, kp};
    ++computed_;
    return kp;
}

std::size_t KeypointCache::size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return entries_.size();
}

void KeypointCache::clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    entries_.clear();
}

}  // namespace gmf::pipeline
