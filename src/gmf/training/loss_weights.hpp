// SPDX-License-Identifier: MIT
// Which training losses are on, and how much each counts (spec §5). Torch-free, so the options of
// `gmf train` can name it without compiling LibTorch (training/losses.hpp computes the terms).
#pragma once

#include <string>

namespace gmf::training {

struct LossWeights {
    double classification = 1.0;     // BCE (spec §5)
    double spectral_matching = 1.0;  // SM (PointDSC's reference default 1)
    double transformation = 0.0;     // T (spec §5: 0 by default; paper Table 4 varies it)
    double regression = 0.0;         // 3DRegNet's regression loss
    bool balanced_classification = false;
    // Beyond the paper (training/hard_negatives.hpp): each hard negative of a set counts
    // 1 + hard_negative times in the BCE (its entry's weight; the mean is still over all B·N
    // entries). 0 = off, the paper's BCE.
    double hard_negative = 0.0;

    // dgr: BCE + its Procrustes loss (the transformation term; losses.hpp);
    // PointDSC: BCE + SM; pointcn (GMF's 3DRegNet): BCE only; 3dregnet: balanced BCE +
    // regression; any other backbone: BCE only.
    static LossWeights for_model(const std::string& model);
    // Throws InvalidArgument naming the field: weights finite and >= 0, at least one > 0.
    void validate() const;
};

}  // namespace gmf::training
