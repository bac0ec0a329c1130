// SPDX-License-Identifier: MIT
// Umbrella header of gmf/io: every file format gmf reads and writes.
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/io/atomic_file.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/kitti.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/npy.hpp"
#include "gmf/io/npz.hpp"
#include "gmf/io/pcd.hpp"
#include "gmf/io/ply.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/io/sha256.hpp"
#include "gmf/io/threedmatch.hpp"
