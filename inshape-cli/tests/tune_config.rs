//! `inshape tune`'s configuration text as each firmware reads it: one
//! section, both axes, the axis never guessed, Marlin's ZV line, and the
//! options that choose the trade-off. Every paste is read by a checker
//! written here from the firmware's documented parser (facts from their
//! sources: mainline Klipper's `klippy/extras/input_shaper.py` and
//! `shaper_defs.py` at 84104bbb, the fork's advanced-features branch,
//! RepRapFirmware's M593 and Marlin's M593 documentation); no firmware code
//! is copied.

mod common;

use std::collections::BTreeMap;
use std::sync::OnceLock;

use serde_json::Value;

use common::{data_path, inshape, stderr, stdout, temp_dir};

const X: &str = "calibration_data_x_synthetic.csv";
const Y: &str = "calibration_data_y_synthetic.csv";

fn path(name: &str) -> String {
    data_path(name).to_str().unwrap().to_string()
}

/// `inshape tune ARGS`, which must exit 0: (stdout, stderr).
fn tune_ok(args: &[&str]) -> (String, String) {
    let mut all = vec!["tune"];
    all.extend_from_slice(args);
    let o = inshape(&all);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
    (stdout(&o), stderr(&o))
}

fn tune_json(args: &[&str]) -> Value {
    let mut all = args.to_vec();
    all.extend(["--format", "json"]);
    serde_json::from_str(&tune_ok(&all).0).expect("one JSON object")
}

/// The part of the table after the `config (...)` heading.
fn paste(table: &str) -> &str {
    let at = table.find("\nconfig (").expect("a config heading");
    let rest = &table[at + 1..];
    &rest[rest.find('\n').map_or(rest.len(), |i| i + 1)..]
}

/// The lines a firmware acts on: not blank, not a comment (`#` or `;`).
fn live(text: &str) -> Vec<&str> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with(';'))
        .collect()
}

/// A Python float as `float()` reads it (digits, sign, dot, exponent).
fn py_float(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let ok = !t.is_empty()
        && t.chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E'));
    match t.parse::<f64>() {
        Ok(v) if ok && v.is_finite() => Ok(v),
        _ => Err(format!("`{t}` is not a float")),
    }
}

/// One axis as Klipper configures it.
#[derive(Debug, Clone, PartialEq)]
enum AxisShaper {
    Named {
        shaper_type: String,
        freq: f64,
        damping: f64,
    },
    Custom {
        a: Vec<f64>,
        t: Vec<f64>,
    },
}

/// The named types and their largest damping_ratio (mainline
/// `shaper_defs.INPUT_SHAPERS`).
const MAINLINE_TYPES: [(&str, f64); 6] = [
    ("zv", 0.99),
    ("mzv", 0.99),
    ("zvd", 0.99),
    ("ei", 0.4),
    ("2hump_ei", 0.3),
    ("3hump_ei", 0.2),
];

/// A mainline type value: a name, or `name(args)` with arguments of plain
/// digits and dots, all named or all positional.
fn mainline_type(value: &str) -> Result<(&str, f64), String> {
    let (name, args) = match value.find('(') {
        Some(i) => {
            let args = value[i + 1..]
                .strip_suffix(')')
                .ok_or_else(|| format!("`{value}`: no closing parenthesis"))?;
            (value[..i].trim(), Some(args))
        }
        None => (value, None),
    };
    let max = MAINLINE_TYPES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, m)| *m)
        .ok_or_else(|| format!("Unsupported shaper type: {value}"))?;
    if let Some(args) = args {
        let mut named = 0;
        let parts: Vec<&str> = args.split(',').map(str::trim).collect();
        for p in &parts {
            let v = match p.split_once('=') {
                Some((k, v)) => {
                    named += 1;
                    if !k.trim().chars().all(|c| c.is_alphanumeric() || c == '_') {
                        return Err(format!("bad argument name in `{value}`"));
                    }
                    v.trim()
                }
                None => p,
            };
            if v.is_empty() || !v.chars().all(|c| c.is_ascii_digit() || c == '.') {
                return Err(format!("`{v}` in `{value}` is not digits and dots"));
            }
        }
        if named != 0 && named != parts.len() {
            return Err(format!("`{value}` mixes named and positional arguments"));
        }
    }
    Ok((name, max))
}

/// `printer.cfg` text as mainline Klipper (`fork` false) or the fork with
/// custom shapers reads its `[input_shaper]` section: exactly one section,
/// only the keys it knows, values it accepts. Returns each configured axis.
fn klipper(text: &str, fork: bool) -> Result<BTreeMap<char, AxisShaper>, String> {
    let lines = live(text);
    let sections: Vec<&&str> = lines.iter().filter(|l| l.starts_with('[')).collect();
    if sections != [&"[input_shaper]"] {
        return Err(format!(
            "expected one [input_shaper] section, found {sections:?}"
        ));
    }
    let mut keys: BTreeMap<String, String> = BTreeMap::new();
    for l in &lines {
        if l.starts_with('[') {
            continue;
        }
        let (k, v) = l
            .split_once(':')
            .or_else(|| l.split_once('='))
            .ok_or_else(|| format!("`{l}` is not `key: value`"))?;
        let k = k.trim().to_string();
        if keys.insert(k.clone(), v.trim().to_string()).is_some() {
            return Err(format!("option `{k}` given twice"));
        }
    }
    let mut axes = BTreeMap::new();
    for key in keys.keys() {
        let known = key == "shaper_type"
            || ["shaper_type_", "shaper_freq_", "damping_ratio_"]
                .iter()
                .chain(if fork {
                    &["shaper_a_", "shaper_t_"][..]
                } else {
                    &[]
                })
                .any(|p| {
                    key.strip_prefix(p)
                        .is_some_and(|a| matches!(a, "x" | "y" | "z"))
                });
        if !known {
            return Err(format!(
                "Option '{key}' is not valid in section 'input_shaper'"
            ));
        }
    }
    for axis in ['x', 'y'] {
        let get = |k: &str| keys.get(&format!("{k}_{axis}"));
        let Some(t) = get("shaper_type").or(keys.get("shaper_type")) else {
            if get("shaper_freq").is_some() || get("shaper_a").is_some() {
                return Err(format!("axis {axis} has values but no shaper_type_{axis}"));
            }
            continue;
        };
        if fork && t == "custom" {
            let list = |k: &str| -> Result<Vec<f64>, String> {
                get(k)
                    .ok_or_else(|| format!("custom needs {k}_{axis}"))?
                    .split(',')
                    .map(py_float)
                    .collect()
            };
            let (a, tt) = (list("shaper_a")?, list("shaper_t")?);
            if a.len() != tt.len() {
                return Err("Shaper A and T parameters must have the same length".into());
            }
            if a.len() > 5 {
                return Err(format!("{} pulses: the kinematic shaper holds 5", a.len()));
            }
            if a.iter().any(|x| x.abs() < 0.001) {
                return Err("All shaper A coefficients must be non-zero".into());
            }
            if a.iter().sum::<f64>() < 0.001 {
                return Err("Shaper A parameter must sum up to a positive number".into());
            }
            if tt.windows(2).any(|w| w[1] < w[0]) {
                return Err("Shaper T parameter is not ordered".into());
            }
            let dur = tt[tt.len() - 1] - tt[0];
            if (tt.len() > 1 && dur < 0.001) || dur > 0.2 {
                return Err(format!("Shaper duration {dur} is outside 0.001 to 0.2 s"));
            }
            axes.insert(axis, AxisShaper::Custom { a, t: tt });
            continue;
        }
        let (name, mut max) = if fork {
            // The fork's named types take no arguments, damping up to 0.25.
            let max = MAINLINE_TYPES
                .iter()
                .find(|(n, _)| n == t)
                .ok_or_else(|| format!("Unsupported shaper type: {t}"))?;
            (max.0, 0.25)
        } else {
            mainline_type(t)?
        };
        if fork {
            max = max.min(0.25);
        }
        let freq = get("shaper_freq").map_or(Ok(0.0), |v| py_float(v))?;
        let damping = get("damping_ratio").map_or(Ok(0.1), |v| py_float(v))?;
        if freq < 0.0 || !(0.0..=max).contains(&damping) {
            return Err(format!(
                "axis {axis}: freq {freq} or damping {damping} out of range"
            ));
        }
        axes.insert(
            axis,
            AxisShaper::Named {
                shaper_type: name.to_string(),
                freq,
                damping,
            },
        );
    }
    Ok(axes)
}

/// The parameters of an M593 line: letter -> value text (quotes removed).
fn m593(line: &str) -> Result<BTreeMap<char, String>, String> {
    let rest = line
        .strip_prefix("M593")
        .ok_or_else(|| format!("`{line}` is not M593"))?;
    let mut out = BTreeMap::new();
    for word in rest.split_whitespace() {
        let mut chars = word.chars();
        let letter = chars.next().unwrap();
        let value: String = chars.collect();
        if !letter.is_ascii_uppercase() || out.insert(letter, value.replace('"', "")).is_some() {
            return Err(format!("bad or repeated parameter `{word}`"));
        }
    }
    Ok(out)
}

/// A RepRapFirmware 3.6 paste: exactly one `M593 P"custom" H.. T..` line
/// with at most 5 impulses (`MaxImpulses`), H the amplitudes but the last
/// (summing below 1), T the strictly increasing delays but the first.
/// Returns (times, amplitudes).
fn rrf(text: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let lines = live(text);
    let [line] = lines.as_slice() else {
        return Err(format!("expected one M593 line, found {lines:?}"));
    };
    let p = m593(line)?;
    if p.get(&'P').map(String::as_str) != Some("custom") || !line.contains("P\"custom\"") {
        return Err(format!("`{line}` is not P\"custom\""));
    }
    if let Some(k) = p.keys().find(|k| !matches!(k, 'P' | 'H' | 'T')) {
        return Err(format!("unexpected parameter {k}"));
    }
    let list = |k: char| -> Result<Vec<f64>, String> {
        p.get(&k)
            .ok_or_else(|| format!("no {k}"))?
            .split(':')
            .map(|v| v.parse::<f64>().map_err(|e| e.to_string()))
            .collect()
    };
    let (h, t) = (list('H')?, list('T')?);
    if h.len() != t.len() || h.len() + 1 > 5 {
        return Err(format!("{} amplitudes and {} delays", h.len(), t.len()));
    }
    if t[0] <= 0.0 || t.windows(2).any(|w| w[1] <= w[0]) || h.iter().sum::<f64>() >= 1.0 {
        return Err(format!("T {t:?} or H {h:?} out of range"));
    }
    let mut a = h.clone();
    a.push(1.0 - h.iter().sum::<f64>());
    let mut times = vec![0.0];
    times.extend(t);
    Ok((times, a))
}

/// Marlin's M593 lines: `M593 X|Y F<Hz> D<zeta>`, F > 0, D in [0, 1];
/// each axis at most once. Returns axis -> (F, D).
fn marlin(text: &str) -> Result<BTreeMap<char, (f64, f64)>, String> {
    let mut out = BTreeMap::new();
    for line in live(text) {
        let p = m593(line)?;
        let axis = match (p.contains_key(&'X'), p.contains_key(&'Y')) {
            (true, false) => 'x',
            (false, true) => 'y',
            _ => return Err(format!("`{line}` names no single axis")),
        };
        let f: f64 = p.get(&'F').ok_or("no F")?.parse().map_err(|_| "bad F")?;
        let d: f64 = p.get(&'D').ok_or("no D")?.parse().map_err(|_| "bad D")?;
        if f <= 0.0 || !(0.0..=1.0).contains(&d) {
            return Err(format!("F {f} or D {d} out of range"));
        }
        if out.insert(axis, (f, d)).is_some() {
            return Err(format!("axis {axis} twice"));
        }
    }
    Ok(out)
}

/// The rows under every `what each firmware gets:` heading of a table.
fn gets(table: &str) -> Vec<&str> {
    let mut rows = Vec::new();
    let mut inside = false;
    for line in table.lines() {
        if line == "what each firmware gets:" {
            inside = true;
        } else if inside && line.starts_with("  ") {
            rows.push(line);
        } else {
            inside = false;
        }
    }
    rows
}

fn single_table(firmware: &str) -> &'static str {
    static T: OnceLock<Vec<(String, String)>> = OnceLock::new();
    let all = T.get_or_init(|| {
        ["klipper", "klipper-fork", "rrf", "marlin"]
            .iter()
            .map(|f| (f.to_string(), tune_ok(&[&path(X), "--firmware", f, "-q"]).0))
            .collect()
    });
    &all.iter().find(|(f, _)| f == firmware).unwrap().1
}

#[test]
fn one_section_per_firmware_that_its_parser_accepts() {
    // Mainline: its recommendation, the tuned mzv(n=4, t=0.698), on axis x
    // only.
    let cfg = klipper(paste(single_table("klipper")), false).unwrap();
    assert_eq!(cfg.keys().collect::<Vec<_>>(), [&'x']);
    assert!(
        matches!(&cfg[&'x'], AxisShaper::Named { shaper_type, freq, damping }
        if shaper_type == "mzv" && *freq == 37.01 && *damping == 0.1),
        "{cfg:?}"
    );
    // The fork: the custom shaper it runs (at most 5 impulses).
    let fork = klipper(paste(single_table("klipper-fork")), true).unwrap();
    let AxisShaper::Custom { a, t } = &fork[&'x'] else {
        panic!("the fork gets a custom shaper: {fork:?}");
    };
    assert!(a.len() <= 5 && a.len() == t.len());
    // The fork's section is not mainline's: mainline refuses its keys.
    let err = klipper(paste(single_table("klipper-fork")), false).unwrap_err();
    assert!(err.contains("not valid"), "{err}");
    // RepRapFirmware: one M593 line.
    let (times, amps) = rrf(paste(single_table("rrf"))).unwrap();
    assert!(times.len() <= 5 && amps.iter().all(|&x| x > 0.0));
    // Marlin: its ZV line for x.
    let m = marlin(paste(single_table("marlin"))).unwrap();
    assert_eq!(m.keys().collect::<Vec<_>>(), [&'x']);
    assert_eq!(m[&'x'], (36.81, 0.1));
}

#[test]
fn the_json_config_of_every_candidate_is_what_its_firmware_reads() {
    for firmware in ["klipper", "klipper-fork", "rrf", "marlin"] {
        let j = tune_json(&[&path(X), "--firmware", firmware]);
        assert_eq!(j["options"]["firmware"], firmware);
        let mut written = 0;
        for c in j["candidates"]
            .as_array()
            .unwrap()
            .iter()
            .chain(j["pareto"].as_array().unwrap())
        {
            let (config, problem) = (&c["config"], &c["config_problem"]);
            assert_ne!(config.is_null(), problem.is_null(), "{firmware}: {c}");
            let Some(text) = config.as_str() else {
                continue;
            };
            written += 1;
            match firmware {
                "klipper" => drop(klipper(text, false).unwrap()),
                "klipper-fork" => drop(klipper(text, true).unwrap()),
                "rrf" => {
                    let (t, a) = rrf(text).unwrap();
                    // The line is the candidate's shaper (7 decimals).
                    let imps = c["shaper"]["impulses"].as_array().unwrap();
                    assert_eq!(imps.len(), t.len());
                    for (i, (t, a)) in imps.iter().zip(t.iter().zip(&a)) {
                        assert!((i["time"].as_f64().unwrap() - t).abs() < 6e-8);
                        assert!((i["amplitude"].as_f64().unwrap() - a).abs() < 3e-7);
                    }
                }
                _ => drop(marlin(text).unwrap()),
            }
        }
        assert!(written >= 1, "{firmware}: no candidate has config text");
        // The top-level config is the recommendation's.
        assert!(
            j["config"].is_string(),
            "{firmware}: {}",
            j["config_problem"]
        );
    }
}

#[test]
fn marlin_gets_its_zv_line_and_the_ei_note_only_for_ei_families() {
    let table = single_table("marlin");
    let p = paste(table);
    // The scan's ZV at 37.0 Hz, damping 0.1, as Marlin's ZV: its echo
    // comes half the undamped period of F later, so F is 37 sqrt(1 - 0.01).
    assert!(p.contains("M593 X F36.81 D0.1\n"), "{p}");
    // Nothing Marlin runs beats the fixed pick: it gets the scan's ZV.
    let line = gets(table)
        .into_iter()
        .find(|l| l.trim_start().starts_with("marlin "))
        .unwrap_or_else(|| panic!("{table}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(words[1..4], ["marlin", "zv", "36.81"], "{line}");
    assert!(
        line.contains("nothing it runs beats the fixed pick"),
        "{line}"
    );
    let j = tune_json(&[&path(X), "--firmware", "marlin"]);
    for c in j["candidates"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let problem = c["config_problem"].as_str().unwrap_or("");
        // Tuned types by their family (`ei(v_tol=0.05)` is an EI).
        let family = name.split('(').next().unwrap();
        let ei = matches!(family, "ei" | "2hump_ei" | "3hump_ei");
        assert_eq!(problem.contains("EI family"), ei, "{name}: {problem}");
        assert_eq!(c["config"].is_string(), c["kind"] == "marlin", "{name}");
        assert_eq!(
            c["kind"] == "marlin",
            name == "zv" && problem.is_empty(),
            "{name}"
        );
    }
    // -o files end with a newline.
    let dir = temp_dir("tune-marlin");
    let file = dir.join("marlin.g");
    let f = file.to_str().unwrap();
    tune_ok(&[&path(X), "--firmware", "marlin", "-o", f]);
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.ends_with('\n'), "{text:?}");
}

#[test]
fn both_axes_give_one_section_with_each_axis_own_shaper() {
    let (x, y) = (path(X), path(Y));
    let j = tune_json(&[&x, &y]);
    let (rx, ry) = (&j["axes"]["x"], &j["axes"]["y"]);
    assert!(j["shared"].is_null());
    // Each axis is the single-axis object of its own file.
    let alone_x = tune_json(&[&x]);
    assert_eq!(rx["fixed_pick"], alone_x["fixed_pick"]);
    assert_eq!(rx["peaks"], alone_x["peaks"]);
    let alone_y = tune_json(&[&y]);
    assert_eq!(ry["fixed_pick"], alone_y["fixed_pick"]);
    assert_eq!(ry["axis"], "y");
    let cfg = klipper(j["config"].as_str().unwrap(), false).unwrap();
    for (axis, r) in [('x', rx), ('y', ry)] {
        let AxisShaper::Named {
            shaper_type, freq, ..
        } = &cfg[&axis]
        else {
            panic!("{cfg:?}");
        };
        // Mainline's recommendation (the first of `recommendations`).
        let rec =
            &r["candidates"][r["recommendations"][0]["candidate_index"].as_u64().unwrap() as usize];
        let family = rec["shaper_type"]
            .as_str()
            .unwrap()
            .split('(')
            .next()
            .unwrap();
        assert_eq!(shaper_type, family.trim());
        assert_eq!(*freq, rec["frequency_hz"].as_f64().unwrap());
    }
    // The fork: both axes in one section too.
    let (table, _) = tune_ok(&[&x, &y, "--firmware", "klipper-fork", "-q"]);
    let fork = klipper(paste(&table), true).unwrap();
    assert_eq!(fork.len(), 2, "{table}");
}

#[test]
fn rrf_and_shared_design_one_shaper_for_the_worst_case_of_both_axes() {
    let (x, y) = (path(X), path(Y));
    let j = tune_json(&[&x, &y, "--firmware", "rrf"]);
    let shared = &j["shared"];
    assert!(shared.is_object(), "{j}");
    let (t, a) = rrf(j["config"].as_str().unwrap()).unwrap();
    assert!(t.len() >= 2 && (a.iter().sum::<f64>() - 1.0).abs() < 1e-6);
    // Each axis's measures of the shared shaper, and the shared measures
    // are the worst of them (worst case over both axes' datasets).
    let per_axis = &shared["per_axis"];
    // RepRapFirmware's recommendation (the third of `recommendations`).
    let rec = &shared["candidates"][shared["recommendations"][2]["candidate_index"]
        .as_u64()
        .unwrap() as usize];
    for key in ["vibrations", "vibrations_centroid"] {
        let worst = per_axis["x"][key]
            .as_f64()
            .unwrap()
            .max(per_axis["y"][key].as_f64().unwrap());
        assert!((worst - rec[key].as_f64().unwrap()).abs() < 1e-12, "{key}");
    }
    // RepRapFirmware 3.4/3.5 shapes every axis with one shaper too.
    let j = tune_json(&[&x, &y, "--firmware", "rrf35"]);
    assert!(j["shared"].is_object(), "{j}");
    let line = live(j["config"].as_str().unwrap());
    assert!(
        line.len() == 1 && line[0].starts_with("M593 P\"custom\" H"),
        "{line:?}"
    );
    // --shared with Klipper: the same shaper on both axes.
    let j = tune_json(&[&x, &y, "--shared"]);
    let cfg = klipper(j["config"].as_str().unwrap(), false).unwrap();
    assert_eq!(cfg[&'x'], cfg[&'y']);
    assert_eq!(j["options"]["shared"], true);
}

#[test]
fn firmware_all_lists_what_each_gets_and_writes_no_config_line() {
    let (x, y) = (path(X), path(Y));
    let (table, _) = tune_ok(&[&x, &y, "--firmware", "all", "-q"]);
    // Nothing a firmware would act on: no section, key or M593 line.
    for line in live(&table) {
        for start in ["[input_shaper]", "shaper_", "damping_ratio_", "M593"] {
            assert!(!line.starts_with(start), "{line}");
        }
    }
    let heading = &table[table.find("\nconfig (").unwrap() + 1..];
    let heading = heading.lines().next().unwrap();
    assert!(
        heading.starts_with("config (all): withheld") && heading.contains("--firmware"),
        "{heading}"
    );
    assert!(paste(&table).trim().is_empty(), "{table}");
    let all = tune_json(&[&x, &y, "--firmware", "all"]);
    assert_eq!(all["options"]["firmware"], "all");
    assert!(all["config"].is_null() && all["config_problem"].is_string());
    // RepRapFirmware's shared design is made only when it is configured.
    assert!(all["shared"].is_null(), "{}", all["shared"]);
    // Each axis's table rows: one per firmware, naming the JSON's candidate.
    let rows = gets(&table);
    assert_eq!(rows.len(), 10, "{table}");
    for (k, axis) in ["x", "y"].iter().enumerate() {
        let r = &all["axes"][axis];
        assert!(r["config"].is_null());
        let candidates = r["candidates"].as_array().unwrap();
        assert!(candidates.iter().all(|c| c["config"].is_null()));
        let recs = r["recommendations"].as_array().unwrap();
        assert_eq!(recs.len(), 5);
        for (rec, row) in recs.iter().zip(&rows[5 * k..5 * k + 5]) {
            let firmware = rec["firmware"].as_str().unwrap();
            let c = &candidates[rec["candidate_index"].as_u64().unwrap() as usize];
            let name = c["name"].as_str().unwrap();
            let kind = match c["kind"].as_str().unwrap() {
                "mainline" => "tuned",
                other => other,
            };
            let expected = format!("{firmware} {kind} {name}");
            let shown: Vec<&str> = row.split_whitespace().collect();
            assert!(
                shown.join(" ").starts_with(&expected),
                "{row} against {expected}"
            );
            // What `--firmware F` recommends and configures is the same.
            let one = tune_json(&[&x, &y, "--firmware", firmware]);
            let own = &one["axes"][axis];
            assert_eq!(own["recommendations"], r["recommendations"], "{firmware}");
            assert_eq!(own["recommended"], rec["candidate"], "{firmware}");
            assert!(
                one["config"].is_string(),
                "{firmware}: {}",
                one["config_problem"]
            );
        }
    }
}

#[test]
fn without_an_axis_no_config_line_is_written() {
    let dir = temp_dir("tune-no-axis");
    let unnamed = dir.join("spectrum.csv");
    std::fs::copy(data_path(X), &unnamed).unwrap();
    let u = unnamed.to_str().unwrap();
    for firmware in ["klipper", "klipper-fork", "rrf", "marlin"] {
        let (table, err) = tune_ok(&[u, "--firmware", firmware]);
        let at = table.find("\nconfig (").unwrap();
        let tail = &table[at..];
        assert!(
            tail.contains("withheld") && tail.contains("--axis"),
            "{tail}"
        );
        assert!(live(&tail[1..]).len() == 1, "{firmware}: {tail}");
        assert!(err.contains("axis"), "{err}");
        let j = tune_json(&[u, "--firmware", firmware]);
        assert!(j["config"].is_null() && j["axis"].is_null());
        assert!(j["candidates"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["config"].is_null()));
    }
    // With --axis the lines come for that axis only.
    let (table, _) = tune_ok(&[u, "--axis", "y", "-q"]);
    let cfg = klipper(paste(&table), false).unwrap();
    assert_eq!(cfg.keys().collect::<Vec<_>>(), [&'y']);
}

#[test]
fn a_bad_option_is_a_usage_error() {
    for args in [
        vec!["--drift", "0.3"],
        vec!["--max-vibrations", "2"],
        vec!["--max-smoothing", "0"],
        vec!["--accel", "-1"],
        vec!["--point", "0"],
    ] {
        let mut all = vec!["tune".to_string(), path(X)];
        all.extend(args.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = all.iter().map(String::as_str).collect();
        let o = inshape(&refs);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn point_k_prints_that_front_point_and_options_are_echoed() {
    let j = tune_json(&[&path(X), "--firmware", "klipper-fork", "--point", "2"]);
    assert_eq!(j["options"]["point"], 2);
    assert_eq!(j["config"], j["pareto"][1]["config"]);
    for key in [
        "max_smoothing",
        "max_vibrations",
        "scv",
        "accel",
        "drift",
        "psd",
    ] {
        assert!(j["options"].get(key).is_some(), "{key}");
    }
    assert_eq!(j["options"]["scv"], 5.0);
    assert_eq!(j["options"]["accel"], 5000.0);
    let (table, _) = tune_ok(&[&path(X), "--firmware", "klipper-fork", "--point", "2", "-q"]);
    let fork = klipper(paste(&table), true).unwrap();
    let AxisShaper::Custom { a, .. } = &fork[&'x'] else {
        panic!()
    };
    let want: Vec<f64> = j["pareto"][1]["shaper"]["impulses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["amplitude"].as_f64().unwrap())
        .collect();
    assert_eq!(a, &want);
    let o = inshape(&["tune", &path(X), "--point", "50"]);
    assert_ne!(o.status.code(), Some(0));
}

#[test]
fn verbose_prints_one_line_per_stage() {
    let (_, err) = tune_ok(&[&path(X), "-v"]);
    for stage in [
        "reading: ",
        "spectrum and peaks: ",
        "fixed scan: ",
        "custom design: ",
    ] {
        let line = err
            .lines()
            .find(|l| l.starts_with(stage))
            .unwrap_or_else(|| panic!("no `{stage}` line: {err}"));
        assert!(line.contains(" s, "), "{line}");
    }
}

/// The shipped spectrum with its `shapers:` columns cut off: what
/// `calibrate_shaper.py -c` writes for raw input (the PSD unnormalised).
fn without_shaper_columns(dir: &std::path::Path) -> String {
    let text = std::fs::read_to_string(data_path(X)).unwrap();
    let cut: String = text
        .lines()
        .map(|l| l.split(',').take(5).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    let file = dir.join("resonances_x_raw.csv");
    std::fs::write(&file, cut).unwrap();
    file.to_str().unwrap().to_string()
}

#[test]
fn a_klipper_column_is_normalised_however_it_is_chosen() {
    let dir = temp_dir("tune-normalise");
    let raw = without_shaper_columns(&dir);
    let by_psd = tune_json(&[&raw, "--psd", "x"]);
    let by_columns = tune_json(&[&raw, "--columns", "freq=freq,psd=psd_x"]);
    assert_eq!(by_psd["fixed_pick"], by_columns["fixed_pick"]);
    assert_eq!(by_psd["peaks"], by_columns["peaks"]);
    assert_eq!(by_columns["datasets"][0]["normalisation"], "applied");
    // A generic file is used as written, and the table and JSON say so.
    let generic = dir.join("other_tool.csv");
    let text = std::fs::read_to_string(&raw).unwrap();
    let two: String = text
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{}\n", f[0], f[1])
        })
        .collect();
    std::fs::write(&generic, two.replacen("freq,psd_x", "hz,power", 1)).unwrap();
    let g = generic.to_str().unwrap();
    let j = tune_json(&[g, "--columns", "freq=hz,psd=power", "--axis", "x"]);
    assert_eq!(j["datasets"][0]["normalisation"], "as_written");
    let (table, _) = tune_ok(&[g, "--columns", "freq=hz,psd=power", "--axis", "x", "-q"]);
    assert!(table.contains("used as written, not normalised"), "{table}");
}

#[test]
fn the_trade_off_flags_reach_the_scan_and_the_echo() {
    let j = tune_json(&[
        &path(X),
        "--max-smoothing",
        "0.12",
        "--max-vibrations",
        "0.05",
        "--scv",
        "5",
        "--accel",
        "5000",
    ]);
    let o = &j["options"];
    assert_eq!(o["max_smoothing"], 0.12);
    assert_eq!(o["max_vibrations"], 0.05);
    // The default pick (2hump_ei at 60 Hz, 0.157 mm) is out of reach.
    assert!(j["fixed_pick"]["smoothing_mm"].as_f64().unwrap() <= 0.12);
    assert!(j["pareto"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["smoothing_mm"].as_f64().unwrap() <= 0.12));
    // A slower corner and acceleration lower every smoothing.
    let base = tune_json(&[&path(X), "--max-smoothing", "0.12"]);
    let soft = tune_json(&[&path(X), "--max-smoothing", "0.12", "--accel", "3000"]);
    let zv = |j: &Value| j["candidates"][0]["smoothing_mm"].as_f64().unwrap();
    assert!(zv(&soft) < zv(&base));
}

/// The figure's note labels as boxes (left, top, right, bottom, px): the
/// text's centre is its x, its baseline its y; the box errs wide (7 px a
/// character, 13 px tall, as the renderer's own estimate).
fn note_boxes(doc: &roxmltree::Document) -> Vec<(String, (f64, f64, f64, f64))> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter(|n| {
            n.attribute("font-size")
                .and_then(|v| v.parse::<f64>().ok())
                .is_some_and(|s| (s - 13.0 / 1.24).abs() < 0.01)
        })
        .map(|n| {
            let text = n.text().unwrap_or("").trim().to_string();
            let x: f64 = n.attribute("x").unwrap().parse().unwrap();
            let y: f64 = n.attribute("y").unwrap().parse().unwrap();
            let half = 3.5 * text.chars().count() as f64;
            (text, (x - half, y - 13.0, x + half, y))
        })
        .collect()
}

#[test]
fn the_figure_decides_at_a_glance() {
    let dir = temp_dir("tune-figure");
    let file = dir.join("tune.svg");
    let f = file.to_str().unwrap();
    tune_ok(&[&path(X), "--firmware", "klipper-fork", "--plot", f, "-q"]);
    let svg = std::fs::read_to_string(&file).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("valid SVG");
    let texts = common::svg_texts(&file);
    // Titles name the file and the axis; the legend carries max_accel and
    // the fixed families' V_c.
    assert!(
        texts
            .iter()
            .any(|t| t.contains("calibration_data_x_synthetic.csv, axis x")),
        "{texts:?}"
    );
    assert!(texts.iter().any(|t| t.contains("max_accel")), "{texts:?}");
    assert!(
        texts.iter().any(|t| t.contains("V_c (centroid clock)")),
        "{texts:?}"
    );
    // A zoomed panel where the front's low vibrations are decided.
    assert!(
        texts.iter().any(|t| t.contains("(vibrations 0 to")),
        "{texts:?}"
    );
    // No two labels overlap: the peaks' and the families' names.
    let boxes = note_boxes(&doc);
    assert!(boxes.len() >= 8, "{boxes:?}");
    for (i, (a, p)) in boxes.iter().enumerate() {
        for (b, q) in &boxes[i + 1..] {
            let overlap = p.0 < q.2 && q.0 < p.2 && p.1 < q.3 && q.1 < p.3;
            assert!(!overlap, "`{a}` {p:?} overlaps `{b}` {q:?}");
        }
    }
    // The recommendation is a ring drawn before (under) the markers at its
    // point, which stay visible: no circle at its centre comes before it.
    let circles: Vec<(f64, f64, f64, &str)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .map(|n| {
            let num = |k: &str| n.attribute(k).unwrap().parse::<f64>().unwrap();
            (
                num("cx"),
                num("cy"),
                num("r"),
                n.attribute("stroke").unwrap_or(""),
            )
        })
        .collect();
    let ring = circles
        .iter()
        .position(|c| c.3 == "#C81E1E" && c.2 == 11.0)
        .expect("a red ring for the recommendation");
    let (x, y) = (circles[ring].0, circles[ring].1);
    let here = |c: &&(f64, f64, f64, &str)| (c.0 - x).abs() <= 1.0 && (c.1 - y).abs() <= 1.0;
    assert_eq!(circles[..ring].iter().filter(here).count(), 0);
}

/// The `$ inshape tune ...` blocks of docs/tune.md: the block under each
/// command is what it prints, run here from the repository root (a
/// `--plot FILE` goes to a scratch directory and a `> FILE` takes stdout,
/// so the block is the `wrote` line); `INSHAPE_UPDATE_DOCS=1` rewrites the
/// blocks from the binary instead of comparing.
#[test]
fn docs_tune_outputs_are_the_binarys() {
    let path = common::root().join("docs").join("tune.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let update = std::env::var_os("INSHAPE_UPDATE_DOCS").is_some();
    let scratch = temp_dir("tune-docs");
    let mut out = String::new();
    let mut rest = text.as_str();
    let mut commands = 0;
    while let Some(at) = rest.find("\n$ inshape tune ") {
        let line_end = at + 1 + rest[at + 1..].find('\n').unwrap();
        let command = &rest[at + 3..line_end];
        let block_end = line_end + 1 + rest[line_end + 1..].find("```").unwrap();
        let (words, redirected) = match command.split_once(" > ") {
            Some((w, _)) => (w, true),
            None => (command, false),
        };
        let mut args: Vec<String> = words.split_whitespace().skip(1).map(String::from).collect();
        let mut plot = None;
        if let Some(k) = args.iter().position(|a| a == "--plot") {
            let name = args[k + 1].clone();
            args[k + 1] = scratch.join(&name).to_string_lossy().into_owned();
            plot = Some((args[k + 1].clone(), name));
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = inshape(&refs);
        assert_eq!(o.status.code(), Some(0), "`{command}`: {}", stderr(&o));
        let shown = if redirected {
            let mut s: String = stderr(&o)
                .lines()
                .filter(|l| l.starts_with("wrote "))
                .map(|l| format!("{l}\n"))
                .collect();
            if let Some((full, name)) = &plot {
                s = s.replace(full.as_str(), name);
            }
            s
        } else {
            stdout(&o)
        };
        if update {
            out.push_str(&rest[..=line_end]);
            out.push_str(&shown);
        } else {
            assert_eq!(
                &rest[line_end + 1..block_end],
                shown,
                "docs/tune.md: the output of `{command}` changed (INSHAPE_UPDATE_DOCS=1 rewrites it)"
            );
        }
        rest = &rest[block_end..];
        commands += 1;
    }
    assert!(commands >= 5, "docs/tune.md shows {commands} tune commands");
    if update {
        out.push_str(rest);
        std::fs::write(&path, out).unwrap();
    }
}

/// The synopsis of `tune` in docs/cli.md names exactly the options of
/// `inshape tune --help` (the global ones but `--timeout` aside).
#[test]
fn docs_cli_tune_synopsis_is_the_binarys() {
    let help = stdout(&inshape(&["tune", "--help"]));
    let skip = ["--quiet", "--verbose", "--force", "--help", "--version"];
    let mut flags: Vec<String> = help
        .lines()
        .map(str::trim_start)
        .filter(|l| l.starts_with('-'))
        .filter_map(|l| {
            l.split([' ', ','])
                .find(|w| w.starts_with("--"))
                .map(str::to_string)
        })
        .filter(|f| !skip.contains(&f.as_str()))
        .collect();
    flags.sort();
    flags.dedup();
    let docs = std::fs::read_to_string(common::root().join("docs").join("cli.md")).unwrap();
    let synopsis = docs
        .lines()
        .find(|l| l.starts_with("`inshape tune FILE..."))
        .expect("docs/cli.md has the tune synopsis");
    let mut shown: Vec<String> = synopsis
        .split(['[', ' ', '|', ']', '`'])
        .filter(|w| w.starts_with("--") || *w == "-o")
        .map(|w| {
            if w == "-o" {
                "--output".to_string()
            } else {
                w.to_string()
            }
        })
        .collect();
    shown.sort();
    shown.dedup();
    assert_eq!(
        shown, flags,
        "docs/cli.md's tune synopsis against `inshape tune --help`"
    );
}
