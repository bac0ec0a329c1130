// SPDX-License-Identifier: MIT
// The unit tests' networks: small enough to build and run in milliseconds.
#pragma once

#include <cstdint>

#include "gmf/models/backbone_config.hpp"

namespace gmf::test {

// `layers` blocks of `channels` channels, GMF on or off; every other setting its default.
inline models::BackboneConfig small_backbone_config(int64_t layers, int64_t channels, bool gmf = false) {
    models::BackboneConfig c;
    c.num_layers = layers;
    c.num_channels = channels;
    c.gmf = gmf;
    return c;
}

}  // namespace gmf::test
