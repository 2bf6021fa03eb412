//! Seeded fuzzing of the adapter core's payload decoder and window logic: hostile payloads
//! (truncated, oversized, mistyped, non-finite, deeply nested, not UTF-8, random bytes,
//! duplicates, seq going back) interleaved with a valid run. Every payload must be used or
//! refused with its reason, the counters must add up, the state must stay bounded, and the
//! updates must be exactly those of the valid run alone: garbage changes nothing.
//!
//! The generator is the crate's own seeded RNG, so a failure replays exactly from its seed.

use lifelong::adaptation::AdapterConfig;
use lifelong::messages::{decode, encode, IoSample, RejectReason, Weights, MAX_PAYLOAD_BYTES};
use lifelong::model_file::ModelFile;
use lifelong::plant::reactor2::TAU;
use lifelong::rng::Rng;
use lifelong::scenario::Scenario;
use lifelong::service::{update_difference, AdapterCore, CoreCounters};
use std::collections::BTreeMap;

const SEED: u64 = 0x5eed_f00d;
/// Hostile payloads per valid sample, on average.
const GARBAGE_PER_SAMPLE: u64 = 70;
/// Valid samples of the run: 20 s of the paper's scenario.
const VALID_SAMPLES: usize = 1600;
/// Longest refusal detail (it goes to the log).
const MAX_DETAIL: usize = 512;

fn model() -> ModelFile {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/lstm.json");
    ModelFile::from_json(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn config() -> AdapterConfig {
    AdapterConfig { warmup: 20, ..AdapterConfig::default() }
}

fn run(samples: usize) -> Vec<IoSample> {
    let scenario = Scenario { duration_s: samples as f64 * TAU, ..Scenario::paper() };
    lifelong::service::SimCore::new(&scenario).map(|(io, _)| io).collect()
}

fn text(s: &IoSample) -> String {
    String::from_utf8(encode(s).unwrap()).unwrap()
}

/// The most samples the core ever holds: the window and one more, or the warm-up's one.
fn window_bound(c: &AdapterConfig) -> usize {
    c.window_len() + 1
}

/// What a hostile payload must be refused as; `None` when its kind may decode (a random
/// byte flip can leave valid JSON), in which case the fuzzer skips it for the equivalence run.
type Expect = Option<RejectReason>;

/// One hostile payload, given the last valid sample sent (the adapter's last seq).
fn hostile(rng: &mut Rng, last: &IoSample, kinds: &mut BTreeMap<&'static str, u64>) -> (Vec<u8>, Expect) {
    use RejectReason::*;
    let valid = text(last);
    let pick = rng.integer_in(0, 17);
    let (kind, payload, expect): (&'static str, Vec<u8>, Expect) = match pick {
        0 => {
            let cut = rng.integer_in(0, valid.len() as u64 - 1) as usize;
            ("truncated", valid.as_bytes()[..cut].to_vec(), Some(Malformed))
        }
        1 => {
            // Oversized: mostly just past the limit, now and then 10 MB.
            let size = if rng.integer_in(0, 200) == 0 {
                10 << 20
            } else {
                MAX_PAYLOAD_BYTES + 1 + rng.integer_in(0, 4096) as usize
            };
            let mut p = valid.clone().into_bytes();
            p.resize(size, b' ');
            ("oversized", p, Some(Malformed))
        }
        2 => {
            let wrong = ["\"1\"", "true", "{}", "[]", "-1", "1.5", "\"\"", "18446744073709551616"];
            let v = wrong[rng.integer_in(0, wrong.len() as u64 - 1) as usize];
            let p = format!(r#"{{"seq":{v},"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}}"#);
            ("wrong type: seq", p.into_bytes(), Some(Malformed))
        }
        3 => {
            let wrong = ["\"0.1\"", "true", "{}", "[0.1]", "-0.1", "\"NaN\""];
            let v = wrong[rng.integer_in(0, wrong.len() as u64 - 1) as usize];
            let p = format!(r#"{{"seq":{},"t":{v},"u":[1,2,3,4,5,6],"y":[1,2,3,4]}}"#, last.seq + 1);
            ("wrong type: t", p.into_bytes(), Some(Malformed))
        }
        4 => {
            let wrong =
                ["1", "\"u\"", "{}", "null", "[[1],2,3,4,5,6]", "[1,2,3,4,5,\"6\"]", "[1,2,3,4,5,true]"];
            let v = wrong[rng.integer_in(0, wrong.len() as u64 - 1) as usize];
            let p = format!(r#"{{"seq":{},"t":0.1,"u":{v},"y":[1,2,3,4]}}"#, last.seq + 1);
            ("wrong type: u", p.into_bytes(), Some(Malformed))
        }
        5 => {
            // Huge arrays that still fit the size limit: the wrong dimension.
            let n = rng.integer_in(7, 20_000) as usize;
            let u = vec!["1"; n].join(",");
            let p = format!(r#"{{"seq":{},"t":0.1,"u":[{u}],"y":[1,2,3,4]}}"#, last.seq + 1);
            let expect = if p.len() > MAX_PAYLOAD_BYTES { Malformed } else { Dimension };
            ("huge array", p.into_bytes(), Some(expect))
        }
        6 => {
            let n = rng.integer_in(0, 5) as usize;
            let y = vec!["0.5"; if n >= 4 { n + 1 } else { n }].join(",");
            let p = format!(r#"{{"seq":{},"t":0.1,"u":[1,2,3,4,5,6],"y":[{y}]}}"#, last.seq + 1);
            ("short or long y", p.into_bytes(), Some(Dimension))
        }
        7 => {
            let bad = ["null", "NaN", "Infinity", "-Infinity", "1e999", "-1e999"];
            let v = bad[rng.integer_in(0, bad.len() as u64 - 1) as usize];
            let i = rng.integer_in(0, 9) as usize;
            let mut values: Vec<String> = last.u.iter().chain(&last.y).map(|x| format!("{x:?}")).collect();
            values[i] = v.to_string();
            let p = format!(
                r#"{{"seq":{},"t":0.1,"u":[{}],"y":[{}]}}"#,
                last.seq + 1,
                values[..6].join(","),
                values[6..].join(",")
            );
            ("non-finite value", p.into_bytes(), Some(NonFinite))
        }
        8 => {
            let bad = ["null", "NaN", "1e999"];
            let v = bad[rng.integer_in(0, 2) as usize];
            let p = format!(r#"{{"seq":{},"t":{v},"u":[1,2,3,4,5,6],"y":[1,2,3,4]}}"#, last.seq + 1);
            ("non-finite t", p.into_bytes(), Some(NonFinite))
        }
        9 => {
            // Deep nesting, past serde_json's recursion limit or not.
            let depth = rng.integer_in(1, 100_000) as usize;
            let p = format!(r#"{{"seq":{}{}"#, "[".repeat(depth), "]".repeat(depth));
            let expect = Some(Malformed);
            ("nested", p.into_bytes(), expect)
        }
        10 => {
            let mut p = valid.clone().into_bytes();
            let at = rng.integer_in(0, p.len() as u64 - 1) as usize;
            p[at] = [0xff, 0xc0, 0x80, 0xfe][rng.integer_in(0, 3) as usize];
            ("not UTF-8", p, Some(Malformed))
        }
        11 => {
            let n = rng.integer_in(0, 512) as usize;
            let p: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
            // Random bytes are never one of our objects; the decoder says so.
            ("random bytes", p, Some(Malformed))
        }
        12 => {
            let mut p = valid.clone().into_bytes();
            for _ in 0..rng.integer_in(1, 4) {
                let at = rng.integer_in(0, p.len() as u64 - 1) as usize;
                p[at] = b"{}[],:\"0123456789.eE-+ntfalsu"[rng.integer_in(0, 28) as usize];
            }
            ("byte flips", p, None)
        }
        13 => {
            let extra = ["\"z\":0", "\"seq\":1", "\"U\":[]", &format!("\"{}\":1", "k".repeat(60_000))];
            let e = extra[rng.integer_in(0, extra.len() as u64 - 1) as usize];
            let p = valid.replacen('{', &format!("{{{e},"), 1);
            ("unknown or repeated field", p.into_bytes(), Some(Malformed))
        }
        14 => {
            let outer = ["[]", "null", "1", "\"io\"", "[1,0.1,[1,2,3,4,5,6],[1,2,3,4]]", " ", ""];
            let v = outer[rng.integer_in(0, outer.len() as u64 - 1) as usize];
            ("not an object", v.as_bytes().to_vec(), Some(Malformed))
        }
        15 => ("duplicate", valid.into_bytes(), Some(Duplicate)),
        _ => {
            if last.seq == 0 {
                ("duplicate", valid.into_bytes(), Some(Duplicate))
            } else {
                let mut old = last.clone();
                old.seq = rng.integer_in(0, last.seq - 1);
                ("out of order", text(&old).into_bytes(), Some(OutOfOrder))
            }
        }
    };
    *kinds.entry(kind).or_default() += 1;
    (payload, expect)
}

fn same_updates(got: &[Weights], want: &[Weights]) {
    assert_eq!(got.len(), want.len(), "number of updates");
    for (g, w) in got.iter().zip(want) {
        assert_eq!(update_difference(g, w), None, "version {}", w.version);
    }
}

fn counted(c: &CoreCounters, reason: RejectReason) -> u64 {
    let r = &c.rejected;
    match reason {
        RejectReason::Malformed => r.malformed,
        RejectReason::Dimension => r.dimension,
        RejectReason::NonFinite => r.non_finite,
        RejectReason::Duplicate => r.duplicate,
        RejectReason::OutOfOrder => r.out_of_order,
        _ => unreachable!("a reason this test does not know"),
    }
}

#[test]
fn hostile_payloads_are_refused_by_reason_and_change_nothing() {
    let file = model();
    let valid = run(VALID_SAMPLES);
    let mut clean = AdapterCore::new(&file, config()).unwrap();
    let want: Vec<Weights> =
        valid.iter().filter_map(|s| clean.handle_payload(&encode(s).unwrap()).unwrap()).collect();
    assert!(want.len() > 100, "{} updates", want.len());

    let mut rng = Rng::new(SEED);
    let mut core = AdapterCore::new(&file, config()).unwrap();
    let bound = window_bound(&config());
    let mut got = Vec::new();
    let mut expected: BTreeMap<RejectReason, u64> = BTreeMap::new();
    let mut kinds = BTreeMap::new();
    let (mut sent, mut skipped, mut longest_detail) = (0u64, 0u64, 0usize);
    for (i, sample) in valid.iter().enumerate() {
        if i > 0 {
            for _ in 0..rng.integer_in(0, 2 * GARBAGE_PER_SAMPLE) {
                let (payload, expect) = hostile(&mut rng, &valid[i - 1], &mut kinds);
                let expect = match expect {
                    Some(reason) => reason,
                    // A payload that may decode goes in only if it is refused.
                    None => match decode::<IoSample>(&payload) {
                        Ok(_) => {
                            skipped += 1;
                            continue;
                        }
                        Err(e) => e.reason(),
                    },
                };
                sent += 1;
                let refused = core.handle_payload(&payload).expect_err("a hostile payload was used");
                assert_eq!(
                    refused.reason,
                    expect,
                    "{}: {:.200}",
                    refused.detail,
                    String::from_utf8_lossy(&payload)
                );
                longest_detail = longest_detail.max(refused.detail.len());
                *expected.entry(expect).or_default() += 1;
            }
        }
        sent += 1;
        if let Some(update) = core.handle_payload(&encode(sample).unwrap()).unwrap() {
            got.push(update);
        }
        if i % 100 == 0 {
            let state = core.checkpoint();
            assert!(state.adapter.window.len() <= bound, "{} samples held", state.adapter.window.len());
        }
    }

    let c = core.counters();
    assert_eq!(c.received, sent);
    assert_eq!(c.received, c.used + c.rejected.total(), "{c:?}");
    assert_eq!(c.used, VALID_SAMPLES as u64);
    for (reason, n) in &expected {
        assert_eq!(counted(&c, *reason), *n, "{reason}");
    }
    assert!(longest_detail <= MAX_DETAIL, "a refusal detail of {longest_detail} bytes");
    same_updates(&got, &want);
    assert_eq!(core.checkpoint().adapter, clean.checkpoint().adapter);
    assert!(sent >= 100_000, "{sent} payloads");
    eprintln!(
        "fuzz: {sent} payloads, {} valid, {} refused ({:?}), {skipped} skipped as decodable; kinds {kinds:?}",
        c.used,
        c.rejected.total(),
        c.rejected
    );
}

/// Seq going forward by any amount is a gap (the window restarts after a warm-up), back or
/// repeated is refused; a model of those rules predicts every counter and every update's end.
#[test]
fn seq_jumps_count_gaps_and_restart_the_window() {
    let file = model();
    let c = config();
    let base = run(2000);
    let mut rng = Rng::new(SEED ^ 1);
    let mut core = AdapterCore::new(&file, c.clone()).unwrap();
    let (mut seq, mut last): (u64, Option<u64>) = (0, None);
    // The plant time of the last sample used: a sample refused in between leaves a hole in
    // the clock, which the adapter counts as a gap as it does a hole in seq.
    let mut last_t: Option<f64> = None;
    let (mut gaps, mut duplicate, mut out_of_order, mut used) = (0u64, 0u64, 0u64, 0u64);
    // Samples used since the last gap; a window closes at warm-up + k·N.
    let mut since_gap = 0usize;
    let mut updates = 0;
    for (i, s) in base.iter().enumerate() {
        let step: i64 = match rng.integer_in(0, 99) {
            0 => -(rng.integer_in(1, 50) as i64),
            1 => 0,
            2 => rng.integer_in(2, 1000) as i64,
            3 => 1 << 40,
            _ => 1,
        };
        seq = if i == 0 { 0 } else { (seq as i64 + step).max(0) as u64 };
        let mut sample = s.clone();
        sample.seq = seq;
        let result = core.handle_payload(&encode(&sample).unwrap());
        match last {
            Some(l) if seq == l => {
                duplicate += 1;
                assert_eq!(result.unwrap_err().reason, RejectReason::Duplicate);
                continue;
            }
            Some(l) if seq < l => {
                out_of_order += 1;
                assert_eq!(result.unwrap_err().reason, RejectReason::OutOfOrder);
                // The next valid seq continues from the last one used.
                seq = l;
                continue;
            }
            Some(l) if seq > l + 1 || last_t.is_some_and(|t| (sample.t - t - TAU).abs() > 0.01 * TAU) => {
                gaps += 1;
                since_gap = 0;
                let state = core.checkpoint().adapter;
                assert_eq!((state.window.len(), state.warmup_left), (1, c.warmup - 1), "after a gap");
            }
            _ => {}
        }
        last = Some(seq);
        last_t = Some(sample.t);
        used += 1;
        since_gap += 1;
        let closes = since_gap > c.warmup && (since_gap - c.warmup) % c.horizon == 0;
        let update = result.unwrap();
        assert_eq!(update.is_some(), closes, "sample {i}, seq {seq}, {since_gap} since the last gap");
        if let Some(w) = update {
            updates += 1;
            assert_eq!(w.seq_end, seq);
            assert_eq!(w.version, updates);
        }
        assert!(core.checkpoint().adapter.window.len() <= window_bound(&c));
    }
    let k = core.counters();
    assert_eq!(
        (k.gaps, k.rejected.duplicate, k.rejected.out_of_order, k.used),
        (gaps, duplicate, out_of_order, used)
    );
    assert_eq!(k.received, k.used + k.rejected.total());
    assert!(gaps > 20 && duplicate > 5 && out_of_order > 5 && updates > 50, "{k:?}");
    eprintln!("seq jumps: {k:?}, {updates} updates");
}
