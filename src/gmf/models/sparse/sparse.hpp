// SPDX-License-Identifier: MIT
// The generalised sparse convolution on LibTorch (issue 3 item 4): coordinate sets and hashing,
// kernel maps, sparse tensors, convolution / transposed convolution / batch norm, and DGR's
// 6-D ResUNet. docs/dgr.md describes the design.
#pragma once

#include "gmf/models/sparse/convolution.hpp"
#include "gmf/models/sparse/coordinate_hash.hpp"
#include "gmf/models/sparse/coordinates.hpp"
#include "gmf/models/sparse/kernel_map.hpp"
#include "gmf/models/sparse/resunet.hpp"
#include "gmf/models/sparse/sparse_tensor.hpp"
