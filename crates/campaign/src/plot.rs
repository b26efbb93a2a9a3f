//! A metric of a sweep against one of its parameters: mean and interquartile range
//! over the seeds at each value, one series per value of a grouping parameter.

use std::path::PathBuf;

use wallfollow_plot::{self as plot, BarPlot, Series, XyPlot};

use super::SweepError;
use super::journal::RESULTS;

/// What to plot.
#[derive(Debug, Clone)]
pub struct PlotRequest {
    /// The sweep's output directory (with results.csv).
    pub dir: PathBuf,
    /// The parameter along x (a grid parameter's dotted path, or `seed`).
    pub x: String,
    /// The metric along y (a results.csv column, e.g. `follower.zigzag_rms_m`).
    pub y: String,
    /// A parameter whose values get one series each.
    pub group: Option<String>,
    /// The SVG to write; default `DIR/plot-<y>-vs-<x>[-by-<group>].svg`.
    pub out: Option<PathBuf>,
}

/// Summary of the values at one x: mean, first and third quartile, count.
fn stats(values: &mut [f64]) -> (f64, f64, f64) {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let q = |p: f64| {
        let h = (n - 1) as f64 * p;
        let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
        values[lo] + (values[hi] - values[lo]) * (h - lo as f64)
    };
    (mean, q(0.25), q(0.75))
}

fn file_part(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') { c } else { '_' })
        .collect()
}

/// Draws the plot; returns the SVG's path. Rows with status `failed` and empty or
/// non-numeric metric cells are left out. If every value of `x` is a number the plot
/// is an x–y chart (a line through the means, interquartile error bars); else a bar
/// chart with one group of bars per value, in the order of the spec.
///
/// # Errors
/// [`SweepError::PlotInput`] (an input error) if results.csv is missing, or has no
/// such parameter or metric, or no numeric value of it; else I/O or drawing.
pub fn plot(req: &PlotRequest) -> Result<PathBuf, SweepError> {
    let path = req.dir.join(RESULTS);
    let input = |message: String| SweepError::PlotInput { path: path.clone(), message };
    let mut reader = csv::ReaderBuilder::new()
        .from_path(&path)
        .map_err(|e| input(format!("cannot read the results of a sweep: {e}")))?;
    let header: Vec<String> =
        reader.headers().map_err(|e| input(format!("no header: {e}")))?.iter().map(str::to_owned).collect();
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(seed_col), Some(status_col)) = (col("seed"), col("status")) else {
        return Err(input("not a sweep's results.csv (no seed and status columns)".to_owned()));
    };
    let params: Vec<&str> = header[1..seed_col].iter().map(String::as_str).chain(["seed"]).collect();
    let metrics: Vec<&str> = header[seed_col + 1..]
        .iter()
        .map(String::as_str)
        .filter(|h| *h != "status" && *h != "error")
        .collect();
    let param_col = |flag: &str, name: &str| {
        if params.contains(&name) {
            Ok(col(name).unwrap_or(seed_col))
        } else {
            Err(input(format!("{flag} {name}: no such parameter (parameters: {})", params.join(", "))))
        }
    };
    let x_col = param_col("--x", &req.x)?;
    let group_col = req.group.as_deref().map(|g| param_col("--group", g)).transpose()?;
    let y_col = match col(&req.y) {
        Some(c) if metrics.contains(&req.y.as_str()) => c,
        _ => {
            let shown: Vec<&str> = metrics.iter().take(40).copied().collect();
            return Err(input(format!("--y {}: no such metric (metrics: {})", req.y, shown.join(", "))));
        }
    };

    // values by group, then by x, in order of first appearance (the spec's order)
    type Column = Vec<(String, Vec<f64>)>;
    let mut groups: Vec<(String, Column)> = Vec::new();
    let mut xs: Vec<String> = Vec::new();
    let mut seeds = std::collections::BTreeSet::new();
    for row in reader.records() {
        let row = row.map_err(|e| input(format!("unreadable row: {e}")))?;
        let cell = |c: usize| row.get(c).unwrap_or("");
        if cell(status_col) != "ok" {
            continue;
        }
        let x = cell(x_col).to_owned();
        if !xs.contains(&x) {
            xs.push(x.clone());
        }
        let g = group_col.map_or_else(String::new, |c| cell(c).to_owned());
        let gi = groups.iter().position(|(name, _)| *name == g).unwrap_or_else(|| {
            groups.push((g.clone(), Vec::new()));
            groups.len() - 1
        });
        let column = &mut groups[gi].1;
        let xi = column.iter().position(|(v, _)| *v == x).unwrap_or_else(|| {
            column.push((x.clone(), Vec::new()));
            column.len() - 1
        });
        if let Ok(y) = cell(y_col).parse::<f64>()
            && y.is_finite()
        {
            column[xi].1.push(y);
            seeds.insert(cell(seed_col).to_owned());
        }
    }
    if groups.iter().all(|(_, c)| c.iter().all(|(_, v)| v.is_empty())) {
        return Err(input(format!("--y {}: no numeric value in any successful run", req.y)));
    }

    let numeric: Option<Vec<f64>> =
        xs.iter().map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite())).collect();
    let labels: Vec<String> = groups
        .iter()
        .map(|(g, _)| match &req.group {
            Some(name) => format!("{name} = {g}"),
            None => req.y.clone(),
        })
        .collect();
    let mut points: Vec<Vec<(f64, f64, f64, f64)>> = Vec::new();
    for (_, column) in &mut groups {
        let mut pts = Vec::new();
        for (x, values) in column.iter_mut() {
            if values.is_empty() {
                continue;
            }
            let (mean, q1, q3) = stats(values);
            let xv = match &numeric {
                Some(_) => x.parse::<f64>().unwrap_or(f64::NAN),
                None => xs.iter().position(|v| v == x).unwrap_or(0) as f64,
            };
            pts.push((xv, mean, q1, q3));
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        points.push(pts);
    }
    let series: Vec<Series<'_>> = labels
        .iter()
        .zip(&points)
        .enumerate()
        .map(|(i, (label, pts))| Series { label, color: plot::default_color(i), points: pts })
        .collect();
    let last = |p: &str| p.rsplit('.').next().unwrap_or(p).to_owned();
    let title = format!("{} by {}, {} seed(s)", req.y, last(&req.x), seeds.len());
    let y_label = format!("{} (mean, IQR)", req.y);
    let out = req.out.clone().unwrap_or_else(|| {
        let mut name = format!("plot-{}-vs-{}", file_part(&req.y), file_part(&req.x));
        if let Some(g) = &req.group {
            name.push_str(&format!("-by-{}", file_part(g)));
        }
        req.dir.join(format!("{name}.svg"))
    });
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(super::io_err(parent))?;
    }
    if numeric.is_some() {
        let p = XyPlot { title: &title, x_label: &req.x, y_label: &y_label, series: &series };
        let svg = plot::xy_svg(&p)?;
        wallfollow_fsio::write_atomic(&out, svg.as_bytes()).map_err(super::io_err(&out))?;
    } else {
        let categories: Vec<&str> = xs.iter().map(String::as_str).collect();
        let p = BarPlot { title: &title, y_label: &y_label, categories: &categories, series: &series };
        let svg = plot::bar_svg(&p)?;
        wallfollow_fsio::write_atomic(&out, svg.as_bytes()).map_err(super::io_err(&out))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_interpolate() {
        let (m, q1, q3) = stats(&mut [4.0, 1.0, 3.0, 2.0]);
        assert_eq!((m, q1, q3), (2.5, 1.75, 3.25));
        assert_eq!(stats(&mut [5.0]), (5.0, 5.0, 5.0));
    }

    #[test]
    fn plots_numeric_and_categorical_x() {
        let d = std::env::temp_dir().join(format!("wallfollow-plot-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join(RESULTS),
            "run,f,d,seed,leader.laps,status,error\n\
             0000,none,0.05,1,2.0,ok,\n0001,none,0.05,2,3.0,ok,\n\
             0002,none,0.06,1,,failed,boom\n0003,none,0.06,2,1.5,ok,\n\
             0004,farther,0.05,1,2.5,ok,\n0005,farther,0.05,2,,ok,\n",
        )
        .unwrap();
        let req = |x: &str, y: &str, group: Option<&str>| PlotRequest {
            dir: d.clone(),
            x: x.into(),
            y: y.into(),
            group: group.map(str::to_owned),
            out: None,
        };
        let p = plot(&req("d", "leader.laps", Some("f"))).unwrap();
        assert_eq!(p, d.join("plot-leader.laps-vs-d-by-f.svg"));
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.contains("f = none") && svg.contains("f = farther"));
        let p = plot(&req("f", "leader.laps", None)).unwrap();
        assert!(std::fs::read_to_string(p).unwrap().contains("farther"));
        for (x, y, needle) in [("nope", "leader.laps", "--x nope"), ("d", "leader.lapz", "--y leader.lapz")] {
            let e = plot(&req(x, y, None)).unwrap_err();
            assert!(e.is_input() && e.to_string().contains(needle), "{e}");
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}
