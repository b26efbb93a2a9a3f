use std::fs;
use std::path::{Path, PathBuf};
use wallfollow_plot::{
    BarPlot, PlotRobot, Series, TrajectoryPlot, XyPlot, bar_png, bar_svg, default_color, trajectory_png,
    trajectory_svg, xy_png, xy_svg,
};

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wallfollow-plot-it-{}-{tag}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// Width and height of a PNG, read from its IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn every_writer_leaves_its_file_only_and_is_deterministic() {
    let d = tmp_dir("all");
    let path = [[0.1, 0.1], [0.5, 0.12], [0.9, 0.4], [0.6, 0.8]];
    let walls = vec![(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], true)];
    let robots = [PlotRobot {
        name: "a,b \"q\"",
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

    for round in 0..2 {
        trajectory_svg(&traj, &d.join("t.svg")).unwrap();
        trajectory_png(&traj, &d.join("t.png")).unwrap();
        xy_svg(&xy, &d.join("xy.svg")).unwrap();
        xy_png(&xy, &d.join("xy.png")).unwrap();
        bar_svg(&bars, &d.join("bar.svg")).unwrap();
        bar_png(&bars, &d.join("bar.png")).unwrap();
        let written: Vec<String> = names(&d).into_iter().filter(|n| !n.ends_with(".first")).collect();
        assert_eq!(written, ["bar.png", "bar.svg", "t.png", "t.svg", "xy.png", "xy.svg"]);
        if round == 0 {
            for f in ["t", "xy", "bar"] {
                fs::rename(d.join(format!("{f}.svg")), d.join(format!("{f}.svg.first"))).unwrap();
                fs::rename(d.join(format!("{f}.png")), d.join(format!("{f}.png.first"))).unwrap();
            }
        }
    }
    for f in ["t.svg", "xy.svg", "bar.svg"] {
        let text = fs::read_to_string(d.join(f)).unwrap();
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{f}: not an SVG document");
        assert_eq!(
            fs::read(d.join(format!("{f}.first"))).unwrap(),
            text.as_bytes(),
            "{f} differs between draws"
        );
    }
    for f in ["t.png", "xy.png", "bar.png"] {
        let bytes = fs::read(d.join(f)).unwrap();
        let (w, h) = png_size(&bytes);
        assert!(w >= 300 && h >= 200, "{f}: {w}x{h}");
        assert_eq!(fs::read(d.join(format!("{f}.first"))).unwrap(), bytes, "{f} differs between draws");
    }
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn a_writer_into_a_missing_directory_fails_and_writes_nothing() {
    let d = tmp_dir("missing");
    let pts = [(1.0, 0.2, 0.1, 0.3)];
    let series = [Series { label: "s", color: default_color(0), points: &pts }];
    let xy = XyPlot { title: "xy", x_label: "x", y_label: "y", series: &series };
    assert!(xy_svg(&xy, &d.join("no/such/dir/xy.svg")).is_err());
    assert!(xy_png(&xy, &d.join("no/such/dir/xy.png")).is_err());
    assert!(names(&d).is_empty());
    let _ = fs::remove_dir_all(&d);
}
