use super::*;
use crate::adaptation::AdapterConfig;
use crate::messages::encode;
use crate::model_file::ModelFile;
use crate::scenario::Scenario;
use crate::service::SimCore;
use std::sync::mpsc;

fn model() -> Arc<ModelFile> {
    Arc::new(ModelFile::from_json(include_str!("../../models/lstm.json")).unwrap())
}

/// Every update in force at once (no probation), so that a few seconds of each plant's own
/// stream already show in its weights.
fn config() -> AdapterConfig {
    AdapterConfig { warmup: 20, probation: None, ..AdapterConfig::default() }
}

fn plant(i: usize) -> PlantId {
    PlantId::new(&format!("p{i}")).unwrap()
}

/// Plant i's samples: the paper's scenario as fleet member i, with drifts apart.
fn payloads(i: usize, seconds: f64) -> Vec<Vec<u8>> {
    let scenario = Scenario { duration_s: seconds, ..Scenario::paper() }.fleet_member(i as u64, 0.3);
    SimCore::new(&scenario).map(|(io, _)| encode(&io).unwrap()).collect()
}

/// Every (plant, version) checkpointed, in order.
type PersistLog = Arc<Mutex<Vec<(PlantId, u64)>>>;

/// A fleet whose events go to a channel; `refuse` names plants the factory refuses; every
/// persisted (plant, version) is logged, for the order check.
fn fleet(
    workers: usize,
    backlog: usize,
    refuse: &'static str,
) -> (Fleet, mpsc::Receiver<FleetEvent>, PersistLog) {
    let file = model();
    let persisted = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&persisted);
    let (tx, rx) = mpsc::channel();
    let tx = Mutex::new(tx);
    let fleet = Fleet::new(
        FleetSettings { workers, backlog },
        Box::new(move |p| {
            if p.as_str() == refuse {
                Err(CoreRefusal::new("refused for the test"))
            } else {
                Ok(AdapterCore::new(&file, config())?)
            }
        }),
        Box::new(move |p, core| lock(&log).push((p.clone(), core.version()))),
        Box::new(move |event| {
            let _ = lock(&tx).send(event);
        }),
    );
    (fleet, rx, persisted)
}

fn updates_of_a_lone_core(payloads: &[Vec<u8>]) -> Vec<Weights> {
    let mut core = AdapterCore::new(&model(), config()).unwrap();
    payloads.iter().filter_map(|p| core.handle_payload(p).unwrap()).collect()
}

fn same_update(a: &Weights, b: &Weights) -> bool {
    (a.version, a.seq_end, &a.theta, a.cost_after) == (b.version, b.seq_end, &b.theta, b.cost_after)
}

#[test]
fn every_plant_gets_the_updates_of_its_own_adapter_whatever_the_interleaving() {
    let plants = 5;
    let streams: Vec<Vec<Vec<u8>>> = (0..plants).map(|i| payloads(i, 6.0)).collect();
    let (fleet, events, persisted) = fleet(3, 8, "");
    // Round robin, one sample of each plant in turn, as a simulated fleet publishes them.
    for k in 0..streams[0].len() {
        for (i, stream) in streams.iter().enumerate() {
            assert!(fleet.submit(&plant(i), stream[k].clone(), Instant::now()));
        }
    }
    fleet.shutdown();
    let mut got: HashMap<PlantId, Vec<Weights>> = HashMap::new();
    let mut joined = Vec::new();
    for event in events.try_iter() {
        match event {
            FleetEvent::Joined { plant, version } => {
                assert_eq!(version, 0);
                assert!(!got.contains_key(&plant), "{plant} joined after its first update");
                joined.push(plant);
            }
            FleetEvent::Update { plant, weights, payload, .. } => {
                assert_eq!(crate::messages::decode::<Weights>(&payload.unwrap()).unwrap(), weights);
                // Checkpointed before it is handed out.
                assert!(lock(&persisted).contains(&(plant.clone(), weights.version)));
                got.entry(plant).or_default().push(weights);
            }
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(joined.len(), plants);
    for (i, stream) in streams.iter().enumerate() {
        let want = updates_of_a_lone_core(stream);
        let have = &got[&plant(i)];
        assert_eq!(have.len(), want.len(), "plant {i}");
        assert!(want.len() >= 3);
        assert!(have.iter().zip(&want).all(|(a, b)| same_update(a, b)), "plant {i}");
    }
    // The plants drift apart, so their weights differ.
    assert_ne!(got[&plant(0)].last().unwrap().theta, got[&plant(1)].last().unwrap().theta);
    let stats = fleet.stats();
    assert_eq!((stats.plants, stats.refused, stats.backlog), (plants, 0, 0));
    assert_eq!(stats.received, (plants * streams[0].len()) as u64);
    assert_eq!(stats.windows, got.values().map(|v| v.len() as u64).sum::<u64>());
}

#[test]
fn a_refused_plant_is_reported_once_and_the_others_go_on() {
    let (fleet, events, _) = fleet(2, 4, "p1");
    let (good, bad) = (payloads(0, 4.0), payloads(1, 4.0));
    let refusal = CoreRefusal::new("refused for the test");
    assert_eq!(fleet.join(&plant(1)), Err(JoinError::Refused { plant: plant(1), refusal }));
    assert_eq!(fleet.join(&plant(1)).unwrap_err().to_string(), "p1 was refused before");
    for (g, b) in good.iter().zip(&bad) {
        assert!(fleet.submit(&plant(0), g.clone(), Instant::now()));
        assert!(!fleet.submit(&plant(1), b.clone(), Instant::now()));
    }
    fleet.shutdown();
    let events: Vec<FleetEvent> = events.try_iter().collect();
    let refused = events.iter().filter(|e| matches!(e, FleetEvent::Refused { .. })).count();
    let updates =
        events.iter().filter(|e| matches!(e, FleetEvent::Update { plant: p, .. } if *p == plant(0)));
    assert_eq!(refused, 1);
    assert_eq!(updates.count(), updates_of_a_lone_core(&good).len());
    assert_eq!(fleet.plants(), vec![plant(0)]);
    assert_eq!(fleet.stats().refused, 1);
    assert!(fleet.with_core(&plant(1), |_| ()).is_none());
    // Stopped: nothing more is taken.
    assert!(!fleet.submit(&plant(0), good[0].clone(), Instant::now()));
}

#[test]
fn bad_payloads_are_reported_per_plant_and_latencies_summarised() {
    let (fleet, events, _) = fleet(1, 2, "");
    assert!(fleet.submit(&plant(7), b"{not json".to_vec(), Instant::now()));
    fleet.record_latency(Duration::from_millis(2));
    fleet.record_latency(Duration::from_millis(4));
    fleet.record_latency(Duration::from_millis(9));
    fleet.shutdown();
    let rejected: Vec<FleetEvent> =
        events.try_iter().filter(|e| matches!(e, FleetEvent::Rejected { .. })).collect();
    assert!(matches!(&rejected[..], [FleetEvent::Rejected { plant: p, .. }] if *p == plant(7)));
    let [median, p99, max] = fleet.stats().latency_ms.unwrap();
    assert!((median - 4.0).abs() < 1e-9 && (p99 - 9.0).abs() < 1e-9 && (max - 9.0).abs() < 1e-9);
    assert_eq!(fleet.with_core(&plant(7), |c| c.counters().received), Some(1));
}
