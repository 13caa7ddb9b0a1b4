use super::panel::{clip_y, y_range, Curve};
use super::run_figures::moving_mean;
use super::*;
use platoon_model::sink::StepSink;
use platoon_model::{Event, EventDetail, FaultKind, Mode, Scenario};
use plotters::prelude::RGBColor;
use std::path::{Path, PathBuf};

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("platoon-plots-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn event(t: f64, vehicle: Option<u32>, detail: EventDetail) -> Event {
    Event {
        step: (t * 1000.0) as u64,
        t,
        vehicle,
        detail,
    }
}

/// A run of 3 followers sampled every 0.5 s over 0-20 s; follower i's e_x is 100 i + t, its
/// e_y is -t, e_theta t / 10.
fn synthetic() -> RunSeries {
    let mut s = Scenario::paper_sim();
    s.platoon.followers = 3;
    let mut r = RunSeries::new(&s, "synthetic");
    r.t = (0..=40).map(|k| f64::from(k) * 0.5).collect();
    let of = |f: &dyn Fn(usize, f64) -> f64, n: usize| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| r.t.iter().map(|t| f(i, *t)).collect())
            .collect()
    };
    r.x = of(&|i, t| 10.0 * t - 5.0 * i as f64, 4);
    r.y = of(&|i, t| 0.1 * t + i as f64, 4);
    r.e_x = of(&|i, t| 100.0 * (i + 1) as f64 + t, 3);
    r.e_y = of(&|_, t| -t, 3);
    r.e_theta = of(&|_, t| t / 10.0, 3);
    r.e_v = of(&|_, _| 0.0, 3);
    r.v_pse = of(&|_, _| 1.0, 3);
    r.u = of(
        &|i, t| if (t * 2.0) as i64 % 2 == 0 { 1.0 } else { -1.0 } + i as f64,
        3,
    );
    r.omega = of(&|_, _| f64::NAN, 3);
    r.estimation = std::array::from_fn(|_| r.t.iter().map(|t| t * 0.01).collect());
    r.gamma_hat = std::array::from_fn(|p| r.t.iter().map(|_| p as f64).collect());
    r.steps = 40;
    for e in [
        event(
            3.0,
            Some(2),
            EventDetail::FaultApplied {
                fault: FaultKind::Kill,
                index: 0,
                action: None,
            },
        ),
        event(
            7.0,
            Some(3),
            EventDetail::ModeEntered {
                mode: Mode::LowSpeed,
            },
        ),
        event(16.0, Some(2), EventDetail::Collision { gap_m: -0.1 }),
    ] {
        r.event(&e).unwrap();
    }
    r
}

/// Parses a CSV of numbers and empty cells: (header, rows).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.ends_with("\r\n"), "{}", path.display());
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| (!c.is_empty()).then(|| c.parse().unwrap()))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn the_csvs_hold_exactly_the_samples_in_the_window_of_the_vehicles_drawn() {
    let r = synthetic();
    let dir = TempDir::new("csv");
    let options = PlotOptions {
        vehicles: Some(vec![3, 1]),
        window: Some([5.0, 15.0]),
        format: Format::Svg,
        csv: true,
    };
    let paths = plot_run_with(&r, &dir.0, &options).unwrap();
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, run_outputs(Format::Svg, true));
    assert!(names.contains(&"errors_x.svg".to_string()), "{names:?}");
    assert!(names.contains(&"errors_x.csv".to_string()), "{names:?}");

    let (header, rows) = read_csv(&dir.0.join("errors_x.csv"));
    assert_eq!(header, ["t_s", "e_x_cm_vehicle_3", "e_x_cm_vehicle_1"]);
    let times: Vec<f64> = (10..=30).map(|k| f64::from(k) * 0.5).collect();
    assert_eq!(rows.len(), times.len());
    for (row, t) in rows.iter().zip(&times) {
        assert_eq!(row[0], Some(*t));
        assert_eq!(row[1], Some(300.0 + t));
        assert_eq!(row[2], Some(100.0 + t));
    }
    let (header, rows) = read_csv(&dir.0.join("trajectories.csv"));
    assert_eq!(
        header,
        [
            "t_s",
            "x_m_vehicle_0",
            "y_m_vehicle_0",
            "x_m_vehicle_3",
            "y_m_vehicle_3",
            "x_m_vehicle_1",
            "y_m_vehicle_1"
        ]
    );
    assert_eq!(rows.len(), times.len());
    assert_eq!(rows[0][3], Some(10.0 * 5.0 - 15.0));
    let (header, rows) = read_csv(&dir.0.join("velocity_control.csv"));
    assert_eq!(
        header,
        [
            "t_s",
            "e_v_m_s_vehicle_3",
            "e_v_m_s_vehicle_1",
            "u_mean_50ms_m_s2_vehicle_3",
            "u_m_s2_vehicle_3",
            "u_mean_50ms_m_s2_vehicle_1",
            "u_m_s2_vehicle_1",
            "omega_rad_s_vehicle_3",
            "omega_rad_s_vehicle_1"
        ]
    );
    // NaN is an empty cell
    assert!(rows.iter().all(|r| r[7].is_none() && r[8].is_none()));
    let (header, rows) = read_csv(&dir.0.join("observer.csv"));
    assert_eq!(header.len(), 1 + 3 + 3, "{header:?}");
    assert_eq!(rows.len(), times.len());
    // the events inside the window only
    let events = std::fs::read_to_string(dir.0.join("events.csv")).unwrap();
    assert_eq!(
        events,
        "t_s,kind,vehicle,label\r\n7,mode_change,3,3 low_speed\r\n"
    );
    // the peaks of the string figure: over the disturbance window inside 5-15 s
    let (header, rows) = read_csv(&dir.0.join("string_stability.csv"));
    assert_eq!(
        header,
        [
            "vehicle",
            "peak_abs_e_x_cm",
            "peak_abs_e_y_cm",
            "peak_abs_e_theta_deg",
            "from_s",
            "to_s",
            "stopped_from_s"
        ]
    );
    let [z0, z1] = r.disturbance_window;
    let (a, b) = (z0.max(5.0), z1.min(15.0));
    assert!(b > a, "the paper's disturbance window meets 5-15 s");
    let last = (b * 2.0).floor() / 2.0;
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0][0], Some(3.0));
    assert_eq!(rows[0][1], Some(300.0 + last));
    assert_eq!(rows[0][2], Some(last));
    assert_eq!(rows[1][0], Some(1.0));
    assert_eq!(rows[1][4], Some(a));
    assert_eq!(rows[1][6], None);
}

#[test]
fn a_stopped_vehicle_is_stopped_from_its_kill_and_its_samples_do_not_widen_the_y_range() {
    let r = synthetic();
    assert_eq!(r.stopped[2], vec![[3.0, f64::INFINITY]]);
    assert!(r.stopped[1].is_empty() && r.stopped[3].is_empty());
    let t: Vec<f64> = (0..10).map(f64::from).collect();
    let calm: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    let wild: Vec<f64> = t
        .iter()
        .map(|t| if *t >= 6.0 { 900.0 } else { 0.5 })
        .collect();
    let c = |y: &'static [f64], off: Vec<[f64; 2]>| Curve {
        off,
        ..Curve::new(
            "v".into(),
            "v".into(),
            RGBColor(0, 0, 0),
            Vec::leak(t.clone()),
            y,
        )
    };
    let calm: &'static [f64] = Vec::leak(calm);
    let wild: &'static [f64] = Vec::leak(wild);
    let [lo, hi] = y_range(
        &[c(calm, vec![]), c(wild, vec![[6.0, f64::INFINITY]])],
        [0.0, 9.0],
    );
    assert!(hi < 1.2 && lo > -1.2, "{lo} {hi}");
    let [_, hi] = y_range(&[c(calm, vec![]), c(wild, vec![])], [0.0, 9.0]);
    assert!(hi > 900.0);
    // a stop that ends (a restart) ends the interval
    let mut r = synthetic();
    r.event(&event(
        9.0,
        Some(2),
        EventDetail::FaultApplied {
            fault: FaultKind::Restart,
            index: 1,
            action: None,
        },
    ))
    .unwrap();
    assert_eq!(r.stopped[2], vec![[3.0, 9.0]]);
}

#[test]
fn event_lines_are_labelled_from_the_event_and_its_vehicle() {
    let label = |v, d| Marker::of(&event(1.0, v, d)).unwrap().label;
    assert_eq!(
        label(
            Some(3),
            EventDetail::FaultApplied {
                fault: FaultKind::Kill,
                index: 0,
                action: None
            }
        ),
        "kill 3"
    );
    assert_eq!(
        label(Some(3), EventDetail::ModeEntered { mode: Mode::Brake }),
        "3 brake"
    );
    assert_eq!(
        label(Some(2), EventDetail::Collision { gap_m: -0.2 }),
        "collision 1-2"
    );
    assert_eq!(label(None, EventDetail::Diverged {}), "diverged");
    assert!(Marker::of(&event(1.0, None, EventDetail::DeadlineMiss {})).is_none());
    // no event colour is a vehicle colour
    for kind in [
        MarkerKind::Fault,
        MarkerKind::ModeChange,
        MarkerKind::Collision,
    ] {
        for v in 1..=20 {
            assert_ne!(kind.color(), vehicle_color(v), "{kind:?} vehicle {v}");
        }
    }
}

#[test]
fn string_peaks_are_the_largest_finite_absolute_errors_per_follower_in_the_window() {
    let mut s = Scenario::paper_sim();
    s.platoon.followers = 3;
    let mut r = RunSeries::new(&s, "three");
    r.t = vec![0.0, 1.0, 2.0];
    r.e_x = vec![
        vec![1.0, -3.0, 2.0],
        vec![0.5, f64::NAN, -0.25],
        vec![0.0, 0.0, 0.0],
    ];
    r.e_y = vec![
        vec![-0.1, 0.0, 0.0],
        vec![0.0, 0.2, 0.0],
        vec![0.0, 0.0, -0.4],
    ];
    r.e_theta = vec![
        vec![0.0; 3],
        vec![0.0, -7.0, 1.0],
        vec![f64::INFINITY, 1e-3, 0.0],
    ];
    let p = string_peaks(&r);
    assert_eq!(p[0], vec![3.0, 0.5, 0.0]);
    assert_eq!(p[1], vec![0.1, 0.2, 0.4]);
    assert_eq!(p[2], vec![0.0, 7.0, 1e-3]);
    // over 1.5-2 s only the last sample counts (the initial offsets are left out)
    let p = string_peaks_in(&r, [1.5, 2.0]);
    assert_eq!(p[0], vec![2.0, 0.25, 0.0]);
    assert_eq!(p[1], vec![0.0, 0.0, 0.4]);
    assert_eq!(p[2], vec![0.0, 1.0, 0.0]);
}

#[test]
fn the_moving_mean_and_the_clip_are_what_they_say() {
    let m = moving_mean(&[1.0, -1.0, 1.0, -1.0, f64::NAN, 3.0], 2);
    assert_eq!(m[0], 0.0);
    assert_eq!(m[2], 0.0);
    assert!(m[4].is_nan());
    assert_eq!(m[3], -1.0, "the NaN beside it is left out");
    assert_eq!(moving_mean(&[2.0, 4.0], 1), vec![2.0, 4.0]);
    let parts = clip_y(&[(0.0, 0.0), (1.0, 10.0), (2.0, 0.0)], -1.0, 5.0);
    assert_eq!(
        parts,
        vec![vec![(0.0, 0.0), (0.5, 5.0)], vec![(1.5, 5.0), (2.0, 0.0)]]
    );
    assert!(clip_y(&[(0.0, 9.0), (1.0, 9.0)], 0.0, 1.0).is_empty());
}

/// Whether `svg` is well formed as far as its tags go: every tag closed in order.
fn tags_balance(svg: &str) -> bool {
    let mut stack: Vec<&str> = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if let Some(after) = rest.strip_prefix("<!--") {
            let Some(j) = after.find("-->") else {
                return false;
            };
            rest = &after[j + 3..];
            continue;
        }
        let Some(j) = rest.find('>') else {
            return false;
        };
        let tag = &rest[1..j];
        rest = &rest[j + 1..];
        if tag.starts_with('?') || tag.ends_with('/') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            if stack.pop() != Some(name.trim()) {
                return false;
            }
        } else {
            stack.push(tag.split_whitespace().next().unwrap_or(""));
        }
    }
    stack.is_empty()
}

#[test]
fn svg_and_pdf_figures_are_well_formed_and_carry_the_mark() {
    let r = synthetic();
    let dir = TempDir::new("formats");
    for format in [Format::Svg, Format::Pdf, Format::Png] {
        let options = PlotOptions {
            format,
            ..PlotOptions::default()
        };
        let paths = plot_run_with(&r, &dir.0, &options).unwrap();
        assert_eq!(paths.len(), RUN_FIGURES.len());
        for p in &paths {
            assert_eq!(p.extension().unwrap().to_str().unwrap(), format.extension());
            let bytes = std::fs::read(p).unwrap();
            match format {
                Format::Svg => {
                    let text = String::from_utf8(bytes).unwrap();
                    let open = text.find("<svg").unwrap();
                    let end = open + text[open..].find('>').unwrap() + 1;
                    assert!(
                        text[end..].trim_start().starts_with(SVG_MARK),
                        "{}",
                        p.display()
                    );
                    assert!(text.trim_end().ends_with("</svg>"));
                    assert!(tags_balance(&text), "{}", p.display());
                    assert!(text.contains("<text"), "{}", p.display());
                }
                Format::Pdf => check_pdf(p, &bytes),
                Format::Png => {
                    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
                    assert!(bytes.windows(16).any(|w| w == b"Software\0platoon"));
                }
            }
        }
    }
    let names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
}

fn check_pdf(p: &Path, bytes: &[u8]) {
    use std::io::Read;
    let name = p.display();
    let find = |from: usize, pat: &[u8]| {
        bytes[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map(|i| i + from)
    };
    let line_at = |at: usize| {
        let end = find(at, b"\n").unwrap();
        std::str::from_utf8(&bytes[at..end]).unwrap()
    };
    assert!(bytes.starts_with(b"%PDF-"), "{name}");
    assert!(bytes.ends_with(b"%%EOF\n"), "{name}");
    assert!(
        find(0, PDF_MARK.as_bytes()).unwrap() < 200,
        "{name}: the mark is near the start"
    );
    let startxref = bytes
        .windows(10)
        .rposition(|w| w == b"startxref\n")
        .unwrap();
    let xref: usize = line_at(startxref + 10).parse().unwrap();
    assert_eq!(line_at(xref), "xref", "{name}");
    let mut at = xref + 5;
    let count: usize = line_at(at).split(' ').nth(1).unwrap().parse().unwrap();
    at += line_at(at).len() + 1;
    assert_eq!(line_at(at), "0000000000 65535 f ");
    at += 20;
    for n in 1..count {
        let entry = line_at(at);
        assert_eq!(entry.len(), 19, "{entry:?}");
        at += 20;
        let offset: usize = entry[..10].parse().unwrap();
        assert_eq!(line_at(offset), format!("{n} 0 obj"), "{name}: object {n}");
    }
    assert!(find(0, format!("/Size {count} ").as_bytes()).is_some());
    // the content stream inflates to drawing operators, the text as filled curves
    let start = find(0, b"stream\n").unwrap() + 7;
    let end = find(start, b"\nendstream").unwrap();
    let mut ops = String::new();
    flate2::read::ZlibDecoder::new(&bytes[start..end])
        .read_to_string(&mut ops)
        .unwrap();
    assert!(ops.starts_with("1 0 0 -1 0 1000 cm"), "{name}");
    for op in [" re f", " l S", " c ", " rg"] {
        assert!(ops.contains(op), "{name}: {op}");
    }
}
