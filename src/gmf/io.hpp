// SPDX-License-Identifier: MIT
// Umbrella header of gmf::io: every file format the project reads and writes.
#pragma once

#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/kitti.hpp"
#include "gmf/io/npy.hpp"
#include "gmf/io/npz.hpp"
#include "gmf/io/pcd.hpp"
#include "gmf/io/ply.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/io/threedmatch.hpp"
