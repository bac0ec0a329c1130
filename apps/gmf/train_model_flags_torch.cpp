// SPDX-License-Identifier: MIT
// `gmf train`'s flags of the network itself: its widths and thresholds, the image encoder, GMF's
// ablations and the options beyond the paper.
#include "train_cli.hpp"

namespace gmf::app {

void add_train_model_flags(CLI::App* cmd, training::TrainOptions& options) {
    models::BackboneConfig& net = options.backbone;
    cmd->add_option("--image-encoder-weights", options.image_encoder_weights,
                    "start the ResNet34 image encoder (--gmf on, --texture-concat features) from "
                    "a torchvision resnet34 file or another gmf model's encoder (a checkpoint or "
                    "a shipped model)");  // existence: TrainOptions::validate (not on --resume)
    cmd->add_flag("--freeze-image-encoder", options.freeze_image_encoder,
                  "do not train the image encoder (its BatchNorms keep their statistics)");
    cmd->add_flag("--gmf-no-fusion1{false}", net.gmf_fusion1,
                  "ablation (with --gmf on): no Fusion-1; Fusion-2 attends to the target image's "
                  "tokens directly");
    cmd->add_flag("--gmf-no-lcpe{false}", net.gmf_lcpe,
                  "ablation (with --gmf on): no LCPE before the Fusion-2 layers");
    add_named_option(cmd, "--texture-concat", net.texture_concat, models::texture_concat_names(),
                     "the paper's concatenation baselines (with --gmf off; pointdsc, pointcn): "
                     "rgb = [x y z r g b] per end point (12-d input), features = ResNet34-layer2 "
                     "features at both end points' pixels concatenated to F_p; needs the views "
                     "and camera-intrinsics.txt");
    add_named_option(
        cmd, "--gmf-lcpe-order", net.gmf_lcpe_order, models::lcpe_order_names(),
        "with --gmf on (pointdsc, pointcn): the order LCPE convolves the "
        "correspondences in: index (the paper) or morton (Z-order of the source points)");
    cmd->add_flag("--gmf-pixel-pe", net.gmf_pixel_pe,
                  "with --gmf on (pointdsc, pointcn): a sinusoidal encoding of each "
                  "correspondence's two pixels added to Fusion-2's queries; needs "
                  "camera-intrinsics.txt");
    cmd->add_flag("--graph-features", net.graph_features,
                  "beyond the paper (pointdsc): two more input channels, the degree and the "
                  "leading eigenvector of each row of the spatial compatibility beta, "
                  "standardised per set (docs/training.md \"Graph features\")");
    cmd->add_option("--layers", net.num_layers, "network blocks")->capture_default_str();
    cmd->add_option("--channels", net.num_channels, "feature width")->capture_default_str();
    cmd->add_option("--sigma-d", net.sigma_d, "σ_d of the spatial compatibility [m]")
        ->capture_default_str();
    cmd->add_option("--inlier-threshold", net.inlier_threshold, "τ of labels and solvers [m]")
        ->capture_default_str();
}

}  // namespace gmf::app
