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

/// `n` robots on short paths spread over a 2 m x 1 m room.
fn crowd(n: usize) -> (Vec<String>, Vec<Vec<[f64; 2]>>) {
    let names = (0..n).map(|i| format!("robot-{i}")).collect();
    let paths = (0..n)
        .map(|i| {
            let x = 0.1 + 1.8 * (i % 100) as f64 / 100.0;
            let y = 0.1 + 0.8 * (i / 100 % 100) as f64 / 100.0;
            vec![[x, y], [x + 0.01, y + 0.005]]
        })
        .collect();
    (names, paths)
}

/// The SVG's `width` and `height` attributes.
fn svg_size(text: &str) -> (u32, u32) {
    let attr = |name: &str| {
        let at = text.find(&format!("{name}=\"")).unwrap_or_else(|| panic!("no {name} in the SVG"));
        let rest = &text[at + name.len() + 2..];
        rest[..rest.find('"').unwrap()].parse::<u32>().unwrap()
    };
    (attr("width"), attr("height"))
}

#[test]
fn many_robots_keep_the_image_size_and_legend_of_a_few_dozen() {
    let walls = vec![(vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], true)];
    let sizes: Vec<((u32, u32), (u32, u32))> = [40, 10_000]
        .iter()
        .map(|&n| {
            let (names, paths) = crowd(n);
            let robots: Vec<PlotRobot> = (0..n)
                .map(|i| PlotRobot {
                    name: &names[i],
                    color: default_color(i),
                    path: &paths[i],
                    start: [paths[i][0][0], paths[i][0][1], 0.0],
                    end: [paths[i][1][0], paths[i][1][1], 0.5],
                    radius_m: 0.037,
                })
                .collect();
            let plot = TrajectoryPlot { title: "crowd", walls: &walls, robots: &robots };
            let svg = trajectory_svg(&plot).unwrap();
            let more = format!("+ {} more robots", n - (wallfollow_plot::LEGEND_ROBOTS - 1));
            assert_svg(&svg, &["robot-0", &more]);
            let last_listed = format!("\nrobot-{}\n", wallfollow_plot::LEGEND_ROBOTS - 2);
            let first_unlisted = format!("\nrobot-{}\n", wallfollow_plot::LEGEND_ROBOTS - 1);
            assert!(svg.contains(&last_listed) && !svg.contains(&first_unlisted), "{n} robots: legend rows");
            (svg_size(&svg), png_size(&trajectory_png(&plot).unwrap()))
        })
        .collect();
    assert_eq!(sizes[0], sizes[1], "40 vs 10,000 robots: (SVG, PNG) sizes");
    let (w, h) = sizes[0].1;
    assert!(w < 1400 && h < 1000, "{w}x{h}");
}
