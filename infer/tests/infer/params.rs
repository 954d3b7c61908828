//! Parameter counts against DenseFusion's (computed from its PyTorch definition) and the PAM
//! paper's Table I.

use burn::prelude::*;
use pam_infer::model::{PamConfig, PamPaths, PoseNetConfig, PoseRefineNetConfig};
use pam_infer::weights::named::{collect, trainable_params};

fn device() -> Device {
    Device::default()
}

#[test]
fn densefusion_linemod_posenet_has_21_440_800_parameters() {
    let _rng = pam_infer::device_rng::lock();
    let net = PoseNetConfig::densefusion(500, 13).init(&device());
    assert_eq!(trainable_params(&net), 21_440_800);
    // Its blocks: the colour network, its ResNet-18 and the fusion trunk.
    assert_eq!(trainable_params(&net.cnn), 17_455_224);
    assert_eq!(trainable_params(&net.cnn.feats), 11_166_912);
    assert_eq!(trainable_params(&net.feat), 675_904);
}

#[test]
fn densefusion_ycb_and_refiner_counts() {
    let _rng = pam_infer::device_rng::lock();
    let dev = device();
    assert_eq!(
        trainable_params(&PoseNetConfig::densefusion(1000, 21).init(&dev)),
        21_449_056
    );
    assert_eq!(
        trainable_params(&PoseRefineNetConfig::new(500, 13).init(&dev)),
        1_934_107
    );
    assert_eq!(
        trainable_params(&PoseRefineNetConfig::new(1000, 21).init(&dev)),
        1_941_331
    );
}

#[test]
fn pam_layout_a_adds_the_papers_0_35_m() {
    let _rng = pam_infer::device_rng::lock();
    let dev = device();
    // Layout A at r = 16 without CAP BatchNorm: +352,714 (21.79 M, the paper's figure).
    let pam = PoseNetConfig::new(500, 13).init(&dev);
    assert_eq!(trainable_params(&pam), 21_440_800 + 352_714);
    // With BAM's CAP BatchNorm: +353,162.
    let bam = PoseNetConfig::new(500, 13)
        .with_pam(PamConfig::new().with_channel_batch_norm(true))
        .init(&dev);
    assert_eq!(trainable_params(&bam), 21_440_800 + 353_162);
    // No paths is DenseFusion.
    let none = PoseNetConfig::new(500, 13)
        .with_pam(PamConfig::new().with_paths(PamPaths::None))
        .init(&dev);
    assert_eq!(trainable_params(&none), 21_440_800);
}

#[test]
fn one_pam_at_640_channels_matches_the_hand_count() {
    let _rng = pam_infer::device_rng::lock();
    // CAP 51,880 (51,960 with BAM's BatchNorm) + GAP 30,921 for C = 640, r = 16, counted by hand.
    let pam = PamConfig::new().init(640, &device());
    assert_eq!(trainable_params(&pam.channel.unwrap()), 51_880);
    let bam = PamConfig::new()
        .with_channel_batch_norm(true)
        .init(640, &device());
    assert_eq!(trainable_params(&bam.channel.unwrap()), 51_960);
    assert_eq!(trainable_params(&pam.geometric.unwrap()), 30_921);
}

#[test]
fn parameter_paths_mirror_densefusion_names() {
    let _rng = pam_infer::device_rng::lock();
    let net = PoseNetConfig::densefusion(500, 13).init(&device());
    let names: Vec<String> = collect(&net, false).into_iter().map(|(n, _)| n).collect();
    for expected in [
        "cnn.feats.conv1.weight",
        "cnn.feats.layer2.0.downsample.weight",
        "cnn.psp.stages.3.weight",
        "cnn.up_1.act.alpha",
        "feat.conv6.bias",
        "head_r.conv4.weight",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} not in {names:?}"
        );
    }
}
