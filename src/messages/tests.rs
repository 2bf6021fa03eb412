use super::*;

fn sample() -> IoSample {
    IoSample {
        seq: 42,
        t: 4.2,
        u: vec![25.0, 0.6, 0.35, 420.0, 5.0, -12.5],
        y: vec![35.0, 0.55, 0.38, 400.0 + 1e-13],
        run: None,
    }
}

fn weights() -> Weights {
    Weights {
        version: 3,
        seq_end: 130,
        t: 13.0,
        model: "lstm".into(),
        theta: vec![0.1, -2.5e-7, 1.0 / 3.0],
        cost_before: Some(0.5),
        cost_after: Some(0.25),
        iterations: 4,
        termination: Some(Termination::CostConverged),
        solve_ms: 0.6,
        accepted: true,
        guarded: false,
        candidate: None,
    }
}

fn reject<M: Message>(json: &str) -> RejectReason {
    match decode::<M>(json.as_bytes()) {
        Ok(_) => panic!("accepted {json}"),
        Err(e) => {
            assert!(!e.to_string().is_empty());
            e.reason()
        }
    }
}

#[test]
fn io_round_trip_is_bit_exact() {
    let s = sample();
    let bytes = encode(&s).unwrap();
    let back: IoSample = decode(&bytes).unwrap();
    assert_eq!(back, s);
    assert_eq!(back.y[3].to_bits(), s.y[3].to_bits());
    assert_eq!(back.seq, 42);
}

#[test]
fn io_malformed_cases_are_refused_with_their_reason() {
    use RejectReason::*;
    let ok = r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#;
    assert!(decode::<IoSample>(ok.as_bytes()).is_ok());
    // Any plant's sizes decode; the adapter checks them against its model.
    let tank = r#"{"seq":1,"t":2.0,"u":[3.1,2.9],"y":[12.4,12.7]}"#;
    assert_eq!(decode::<IoSample>(tank.as_bytes()).unwrap().u, [3.1, 2.9]);
    let cases = [
        ("", Malformed),
        ("not json", Malformed),
        (r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]"#, Malformed),
        (r#"{"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, Malformed),
        (r#"{"seq":-1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, Malformed),
        (r#"{"seq":1.5,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, Malformed),
        (r#"{"seq":"1","t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, Malformed),
        (r#"{"seq":1,"t":-0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, Malformed),
        (r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,"6"],"y":[1,2,3,4]}"#, Malformed),
        (r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4],"z":0}"#, Malformed),
        (r#"[1,0.1,[1,2,3,4,5,6],[1,2,3,4]]"#, Malformed),
        (r#"{"seq":1,"t":0.1,"u":[],"y":[1,2,3,4]}"#, Dimension),
        (r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[]}"#, Dimension),
        (r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,null,3,4]}"#, NonFinite),
        (r#"{"seq":1,"t":0.1,"u":[1,2,NaN,4,5,6],"y":[1,2,3,4]}"#, NonFinite),
        (r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,-Infinity]}"#, NonFinite),
        (r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,1e999]}"#, NonFinite),
        (r#"{"seq":1,"t":null,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, NonFinite),
    ];
    for (json, reason) in cases {
        assert_eq!(reject::<IoSample>(json), reason, "{json}");
    }
    assert_eq!(decode::<IoSample>(&[0xff, 0xfe]).unwrap_err().reason(), Malformed);
}

#[test]
fn encoding_refuses_what_decoding_refuses() {
    let mut s = sample();
    s.y[1] = f64::NAN;
    assert_eq!(encode(&s).unwrap_err().reason(), RejectReason::NonFinite);
    let mut w = weights();
    w.theta[2] = f64::INFINITY;
    assert_eq!(encode(&w).unwrap_err().reason(), RejectReason::NonFinite);
}

#[test]
fn weights_round_trip_and_checks() {
    let w = weights();
    let back: Weights = decode(&encode(&w).unwrap()).unwrap();
    assert_eq!(back, w);
    assert!(back.theta.iter().zip(&w.theta).all(|(a, b)| a.to_bits() == b.to_bits()));
    // A cost that could not be computed travels as null.
    let mut nan_cost = weights();
    nan_cost.cost_before = Some(f64::NAN);
    let back: Weights = decode(&encode(&nan_cost).unwrap()).unwrap();
    assert_eq!(back.cost_before, None);
    let text = String::from_utf8(encode(&w).unwrap()).unwrap();
    for (from, to, reason) in [
        ("\"lstm\"", "\"rnn\"", RejectReason::Malformed),
        ("\"solve_ms\":0.6", "\"solve_ms\":-1", RejectReason::Malformed),
        ("\"solve_ms\":0.6", "\"solve_ms\":null", RejectReason::NonFinite),
        ("[0.1,", "[null,", RejectReason::NonFinite),
        ("\"version\":3", "\"version\":-3", RejectReason::Malformed),
        ("\"cost_converged\"", "\"sleepy\"", RejectReason::Malformed),
    ] {
        assert!(text.contains(from), "{from} not in {text}");
        assert_eq!(reject::<Weights>(&text.replacen(from, to, 1)), reason, "{to}");
    }
    let empty = text.replacen("[0.1,-2.5e-7,0.3333333333333333]", "[]", 1);
    assert_eq!(reject::<Weights>(&empty), RejectReason::Malformed);
}

#[test]
fn truth_round_trip_and_checks() {
    let t = Truth { seq: 7, t: 0.7, params: [("kA".to_string(), 0.336)].into_iter().collect() };
    let text = encode(&t).unwrap();
    assert_eq!(std::str::from_utf8(&text).unwrap(), r#"{"seq":7,"t":0.7,"params":{"kA":0.336}}"#);
    assert_eq!(decode::<Truth>(&text).unwrap(), t);
    assert_eq!(reject::<Truth>(r#"{"seq":7,"t":0.7,"params":{}}"#), RejectReason::Malformed);
    assert_eq!(reject::<Truth>(r#"{"seq":7,"t":0.7,"params":{"kA":NaN}}"#), RejectReason::NonFinite);
}

#[test]
fn metrics_round_trip() {
    let m = Metrics {
        protocol_version: PROTOCOL_VERSION,
        uptime_s: 1.5,
        samples_received: 10,
        samples_used: 8,
        rejected: Rejections { malformed: 1, non_finite: 1, ..Rejections::default() },
        gaps: 0,
        windows_solved: 0,
        updates_refused: 0,
        updates_gated: 0,
        weights_published: 0,
        last_solve_ms: None,
        median_solve_ms: None,
        version: 0,
        last_seq: Some(7),
    };
    assert_eq!(decode::<Metrics>(&encode(&m).unwrap()).unwrap(), m);
    assert_eq!(m.rejected.total(), 2);
    let mut bad = m.clone();
    bad.uptime_s = f64::NAN;
    assert!(encode(&bad).is_err());
}

#[test]
fn reasons_have_distinct_names() {
    let names: std::collections::BTreeSet<_> = RejectReason::ALL.iter().map(|r| r.as_str()).collect();
    assert_eq!(names.len(), RejectReason::ALL.len());
}

#[test]
fn oversized_payloads_are_refused_unparsed() {
    let ok = encode(&sample()).unwrap();
    // Padding with whitespace keeps it valid JSON: only the length is wrong.
    let mut padded = ok.clone();
    padded.resize(MAX_PAYLOAD_BYTES, b' ');
    assert!(decode::<IoSample>(&padded).is_ok());
    padded.push(b' ');
    let e = decode::<IoSample>(&padded).unwrap_err();
    assert_eq!(e, MessageError::TooLarge { size: MAX_PAYLOAD_BYTES + 1, limit: MAX_PAYLOAD_BYTES });
    assert_eq!(e.reason(), RejectReason::Malformed);
    assert!(e.to_string().contains(&MAX_PAYLOAD_BYTES.to_string()), "{e}");
    // Not even UTF-8 is checked first.
    assert!(matches!(decode::<IoSample>(&vec![0xff; 10 << 20]), Err(MessageError::TooLarge { .. })));
    // Weights have their own, larger limit.
    let mut w = encode(&weights()).unwrap();
    w.resize(MAX_PAYLOAD_BYTES * 4, b' ');
    assert!(decode::<Weights>(&w).is_ok());
    w.resize(MAX_WEIGHTS_BYTES + 1, b' ');
    assert!(matches!(decode::<Weights>(&w), Err(MessageError::TooLarge { .. })));
}

#[test]
fn parser_messages_are_bounded() {
    let long = format!(r#"{{"{}":1,"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}}"#, "k".repeat(50_000));
    let e = decode::<IoSample>(long.as_bytes()).unwrap_err();
    assert_eq!(e.reason(), RejectReason::Malformed);
    assert!(e.to_string().len() < 400, "{} bytes", e.to_string().len());
    assert!(e.to_string().contains("unknown field"), "{e}");
}
