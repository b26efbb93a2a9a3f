use wallfollow_plot::{
    BarPlot, PlotRobot, Series, TrajectoryPlot, XyPlot, bar_png, bar_svg, default_color, trajectory_png,
    trajectory_svg, xy_png, xy_svg,
};

/// Width and height of a PNG, read from its IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

fn assert_svg(text: &str, must_contain: &[&str]) {
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "not an SVG document");
    for s in must_contain {
        assert!(text.contains(s), "the SVG lacks {s:?}");
    }
}

#[test]
fn every_renderer_is_whole_and_deterministic() {
    let path = [[0.1, 0.1], [0.5, 0.12], [0.9, 0.4], [0.6, 0.8]];
    let walls = vec![(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], true)];
    let robots = [PlotRobot {
        name: "a,b \"q\" <c>",
        color: default_color(0),
        path: &path,
        start: [0.1, 0.1, 0.0],
        end: [0.6, 0.8, 1.5],
        radius_m: 0.037,
    }];
    let traj = TrajectoryPlot { title: "square", walls: &walls, robots: &robots };
    let pts = [(1.0, 0.2, 0.1, 0.3), (2.0, 0.4, 0.3, 0.5)];
    let series = [Series { label: "laps", color: default_color(1), points: &pts }];
    let xy = XyPlot { title: "xy", x_label: "x (m)", y_label: "y (m)", series: &series };
    let bars = BarPlot { title: "bars", y_label: "laps", categories: &["a", "b"], series: &series };

    let svgs = [trajectory_svg(&traj).unwrap(), xy_svg(&xy).unwrap(), bar_svg(&bars).unwrap()];
    assert_svg(&svgs[0], &["square", "a,b", "<polyline"]);
    assert!(!svgs[0].contains("<c>"), "a name is escaped in the SVG");
    assert_svg(&svgs[1], &["xy", "laps", "x (m)"]);
    assert_svg(&svgs[2], &["bars", "laps", "<rect"]);
    assert_eq!(svgs, [trajectory_svg(&traj).unwrap(), xy_svg(&xy).unwrap(), bar_svg(&bars).unwrap()]);

    let pngs = [trajectory_png(&traj).unwrap(), xy_png(&xy).unwrap(), bar_png(&bars).unwrap()];
    for png in &pngs {
        let (w, h) = png_size(png);
        assert!(w >= 300 && h >= 200, "{w}x{h}");
    }
    assert_eq!(pngs, [trajectory_png(&traj).unwrap(), xy_png(&xy).unwrap(), bar_png(&bars).unwrap()]);
}
