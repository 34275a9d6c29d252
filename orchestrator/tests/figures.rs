//! The learning-curve figure with many arms: its legend stands beside the curves, not over
//! them, and the arms' colours differ.

/// What a test needs from outside the repository (here, the font): the workspace's one skip
/// helper.
#[path = "../../tests/src/needs.rs"]
mod needs;

use orchestrator::ArmSummary;

/// An arm whose median error is `y` at every iteration `0..=k`.
fn flat_arm(name: &str, y: f64, k: usize) -> ArmSummary {
    let curve = vec![y; k + 1];
    let quart = vec![[y, y]; k + 1];
    serde_json::from_value(serde_json::json!({
        "experiment": "many", "arm": name, "trials": 3,
        "initial_train_median": y, "initial_test_median": y,
        "final_train_median": y, "final_train_quartiles": [y, y],
        "final_test_median": y, "final_test_quartiles": [y, y],
        "share_train_zero": 0.0, "paper": "", "paper_train_median": null,
        "paper_test_median": null, "train_curve_median": curve,
        "train_curve_quartiles": quart, "test_curve_median": curve,
        "test_curve_quartiles": quart,
    }))
    .expect("an arm summary")
}

/// Twelve arms, flat lines from the bottom of the panel to its top: each arm's colour is drawn
/// in the right quarter of the training panel, where a legend inside the curves covers the
/// upper lines; the twelve colours differ.
#[test]
fn a_figure_of_twelve_arms_keeps_its_legend_off_the_curves() {
    let font = std::path::PathBuf::from(
        std::env::var("LFC_FONT").unwrap_or_else(|_| orchestrator::DEFAULT_FONT.into()),
    );
    if needs::existing(
        &font,
        "the figures' font",
        "apt-get install fonts-dejavu-core",
    )
    .is_none()
    {
        return;
    }
    let arms: Vec<ArmSummary> = (0..12)
        .map(|i| flat_arm(&format!("arm {i}"), 0.02 * (i + 1) as f64, 10))
        .collect();
    let refs: Vec<&ArmSummary> = arms.iter().collect();
    let (buf, (w, h)) = orchestrator::learning_curves_rgb("many", &refs).expect("drawn");
    let pixel = |x: u32, y: u32| {
        let i = ((y * w + x) * 3) as usize;
        (buf[i], buf[i + 1], buf[i + 2])
    };
    for i in 0..12 {
        let colour = orchestrator::arm_colour(i);
        let found = (450..570)
            .flat_map(|x| (0..h).map(move |y| (x, y)))
            .any(|(x, y)| pixel(x, y) == colour);
        assert!(
            found,
            "arm {i}'s line shows in the right of the training panel"
        );
    }
    let distinct: std::collections::HashSet<(u8, u8, u8)> =
        (0..12).map(orchestrator::arm_colour).collect();
    assert_eq!(distinct.len(), 12);
}
