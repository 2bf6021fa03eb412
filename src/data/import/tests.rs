use super::*;
use crate::recording::RecordingWriter;
use crate::signals::Signal;
use std::collections::BTreeMap;

/// A one-input, one-output plant sampled every 2 s, with its time in column `time`.
fn tank() -> Signals {
    let signal = |name: &str| Signal { name: name.into(), unit: String::new(), min: None, max: None };
    Signals {
        name: "tank".into(),
        tau: 2.0,
        time_column: Some("time".into()),
        inputs: vec![signal("v")],
        outputs: vec![signal("h")],
    }
}

/// `rows` rows τ apart from t0, h = 10 + k, v = k / 10, with an extra column.
fn log(t0: f64, rows: usize) -> String {
    let mut text = String::from("h,note,time,v\n");
    for k in 0..rows {
        text.push_str(&format!("{},x,{},{}\n", 10 + k, t0 + 2.0 * k as f64, k as f64 / 10.0));
    }
    text
}

fn error(text: &str) -> (Location, ImportErrorKind) {
    let e = parse_csv_log("log.csv", text, &tank()).unwrap_err();
    assert_eq!(e.file, "log.csv");
    (e.at, e.kind)
}

fn line(line: usize, column: Option<(usize, &str)>) -> Location {
    Location::Line { line, column: column.map(|(c, n)| (c, n.to_string())) }
}

#[test]
fn columns_are_matched_by_name_in_any_order_and_extra_ones_ignored() {
    let s = parse_csv_log("log.csv", &log(100.0, 3), &tank()).unwrap();
    assert_eq!((s.rows, s.segments.len()), (3, 1));
    assert_eq!(s.segments[0].inputs, [[0.0], [0.1], [0.2]]);
    assert_eq!(s.segments[0].outputs, [[10.0], [11.0], [12.0]]);
    // Without a time_column the time is `t`.
    let plain = Signals { time_column: None, ..tank() };
    assert!(matches!(
        parse_csv_log("log.csv", &log(0.0, 2), &plain).unwrap_err().kind,
        ImportErrorKind::MissingColumn(ref c) if c == "t"
    ));
    assert!(parse_csv_log("log.csv", &log(0.0, 2).replace("time", "t"), &plain).is_ok());
}

#[test]
fn a_step_other_than_tau_splits_segments_within_the_tolerance() {
    let mut text = log(0.0, 4);
    text.push_str("20,x,9,1\n21,x,11.01,1\n"); // 6 -> 9 is a gap; 9 -> 11.01 within 1 % of τ
    let s = parse_csv_log("log.csv", &text, &tank()).unwrap();
    assert_eq!(s.segments.iter().map(Sequence::len).collect::<Vec<_>>(), [4, 2]);
    assert!(step_tolerance(2.0) > 0.02 && step_tolerance(2.0) < 0.021);
    let jump = text.replace("11.01", "11.1");
    assert_eq!(parse_csv_log("log.csv", &jump, &tank()).unwrap().segments.len(), 3);
}

#[test]
fn each_bad_log_is_refused_with_its_line_and_column() {
    let good = log(0.0, 3);
    let missing = good.replace("h,note", "height,note");
    assert_eq!(error(&missing), (line(1, None), ImportErrorKind::MissingColumn("h".into())));
    let not_a_number = good.replace("11,x,2,", "11,x,2s,");
    assert_eq!(error(&not_a_number), (line(3, Some((3, "time"))), ImportErrorKind::NotANumber("2s".into())));
    let nan = good.replace("11,x", "NaN,x");
    assert_eq!(error(&nan), (line(3, Some((1, "h"))), ImportErrorKind::NonFinite("NaN".into())));
    let infinite = good.replace(",0.2\n", ",inf\n");
    assert_eq!(error(&infinite), (line(4, Some((4, "v"))), ImportErrorKind::NonFinite("inf".into())));
    let backwards = good.replace("12,x,4,", "12,x,1,");
    assert_eq!(
        error(&backwards),
        (line(4, Some((3, "time"))), ImportErrorKind::BackwardsTime { found: 1.0, previous: 2.0 })
    );
    let short = good.replace("11,x,2,0.1", "11,x,2");
    assert_eq!(error(&short), (line(3, None), ImportErrorKind::CellCount { expected: 4, found: 3 }));
    assert_eq!(error("h,note,time,v\n"), (line(2, None), ImportErrorKind::Empty("data row")));
    assert_eq!(error(""), (Location::Log, ImportErrorKind::Empty("header")));
    let message = parse_csv_log("a/log.csv", &not_a_number, &tank()).unwrap_err().to_string();
    assert_eq!(message, "a/log.csv:3, column 3 (time): not a number: '2s'");
}

fn segments(lengths: &[usize]) -> Vec<Sequence> {
    let mut k = 0.0;
    lengths
        .iter()
        .map(|&n| {
            let mut s = Sequence::default();
            for _ in 0..n {
                k += 1.0;
                s.inputs.push(vec![k]);
                s.outputs.push(vec![-k]);
            }
            s
        })
        .collect()
}

#[test]
fn segments_are_cut_and_short_remainders_dropped() {
    let (sequences, dropped) = cut_segments(&segments(&[25, 13, 4]), 10, 4);
    assert_eq!(sequences.iter().map(Sequence::len).collect::<Vec<_>>(), [10, 10, 5, 10]);
    assert_eq!(dropped, 3 + 4);
}

#[test]
fn assignment_is_reproducible_for_a_seed_and_fills_every_asked_split() {
    let data = segments(&[200]);
    let config =
        ImportConfig { samples: 10, washout: 2, validation_fraction: 0.1, ..ImportConfig::default() };
    let a = build_dataset(&tank(), &data, &config).unwrap();
    let b = build_dataset(&tank(), &data, &config).unwrap();
    let c = build_dataset(&tank(), &data, &ImportConfig { seed: 2, ..config.clone() }).unwrap();
    assert_eq!(a.splits, b.splits);
    assert_ne!(a.splits, c.splits);
    let counts: Vec<(Split, usize)> = a.splits.iter().map(|(s, q)| (*s, q.len())).collect();
    assert_eq!(counts, [(Split::Train, 14), (Split::Validation, 2), (Split::Test, 4)]);
    assert_eq!(a.manifest.split(Split::Validation).unwrap().files[1], "validation/validation_001.csv");
    assert_eq!((a.manifest.system, a.manifest.washout_samples), (None, 2));
    // Output normalisation from the training split only.
    let train_max = a.splits[0].1.iter().flat_map(|s| &s.outputs).map(|y| y[0]).fold(f64::MIN, f64::max);
    assert_eq!(a.manifest.normalisation.output_max, [train_max]);
    let text = serde_json::to_string(&a.manifest).unwrap();
    assert_eq!(DatasetManifest::from_json(&text).unwrap(), a.manifest);
}

#[test]
fn too_little_data_for_the_splits_is_refused() {
    let config =
        ImportConfig { samples: 10, washout: 2, validation_fraction: 0.2, ..ImportConfig::default() };
    let e = build_dataset(&tank(), &segments(&[15]), &config).unwrap_err();
    assert_eq!(e.kind, ImportErrorKind::TooLittleData { sequences: 2, samples: 10, needed: 3 });
    let e = build_dataset(&tank(), &segments(&[25]), &ImportConfig { washout: 10, ..config }).unwrap_err();
    assert!(matches!(e.kind, ImportErrorKind::Settings(_)));
}

fn recording(samples: &[(u64, f64, usize)]) -> Recording {
    let plant = PlantId::new("p1").unwrap();
    let mut w = RecordingWriter::new(std::io::Cursor::new(Vec::new()), &BTreeMap::new()).unwrap();
    for (i, &(seq, t, n_u)) in samples.iter().enumerate() {
        let sample = IoSample { seq, t, u: vec![1.0; n_u], y: vec![2.0], run: None };
        let log_time = 1_000 + i as u64;
        w.write(&io_key(&plant), log_time, log_time, &crate::messages::encode(&sample).unwrap()).unwrap();
    }
    Recording::from_bytes(&w.finish().unwrap().into_inner()).unwrap()
}

#[test]
fn recorded_samples_split_at_seq_and_time_gaps_and_wrong_sizes_are_named() {
    let plant = PlantId::new("p1").unwrap();
    let r = recording(&[(0, 0.0, 1), (1, 2.0, 1), (3, 4.0, 1), (4, 6.0, 1), (5, 10.0, 1)]);
    let s = parse_recording("r.mcap", &r, &plant, &tank()).unwrap();
    assert_eq!(s.segments.iter().map(Sequence::len).collect::<Vec<_>>(), [2, 2, 1]);
    let bad = recording(&[(0, 0.0, 1), (1, 2.0, 2)]);
    let e = parse_recording("r.mcap", &bad, &plant, &tank()).unwrap_err();
    assert_eq!(e.at, Location::Message { seq: 1, log_time: 1_001 });
    assert_eq!(e.kind, ImportErrorKind::Dimension { field: "u", expected: 1, found: 2 });
    assert_eq!(
        e.to_string(),
        "r.mcap, sample seq 1 (log time 1001 ns): u has 2 values, the signal description 1"
    );
    let other = PlantId::new("p2").unwrap();
    assert!(matches!(
        parse_recording("r.mcap", &r, &other, &tank()).unwrap_err().kind,
        ImportErrorKind::Empty(_)
    ));
}
