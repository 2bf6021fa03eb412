//! The adapter daemon's fleet: one [`AdapterCore`] per plant, samples submitted from any thread
//! (Zenoh's receive thread, in the daemon), windows solved on a bounded pool of worker threads.
//!
//! Each plant has its own inbox. A plant with samples waiting is queued once for the workers; a
//! worker takes the samples waiting in that inbox (up to 64), handles them in order, and puts the
//! plant back at the end of the queue if more are waiting. So one plant's samples are handled in
//! order by one worker at a time, while the other workers serve the other plants: a slow plant
//! holds up at most one worker, never another plant's samples. An inbox holds at most `backlog`
//! samples; past it [`Fleet::submit`] waits (in the daemon Zenoh then holds back the
//! publisher), so nothing is dropped and memory stays bounded however far a plant falls behind.

use super::adapter::{AdapterCore, CoreError, Rejected};
use crate::messages::{encode, MessageError, Weights};
use crate::stats::percentiles;
use crate::topics::PlantId;
use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, RwLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Window latencies kept for the percentiles.
const LATENCIES_KEPT: usize = 10_000;
/// Samples a worker takes from one plant at a time before it serves the next plant.
const BATCH: usize = 64;
/// What an emptied inbox keeps of its capacity: enough for a plant sampled in real time, whose
/// samples arrive one by one. A burst (a replay, a simulator at full speed, a backlog after a
/// pause) grows an inbox to its bound, 256 samples or about 10 KiB of entries, which 10 000 idle
/// plants would otherwise keep.
const IDLE_INBOX_CAPACITY: usize = 4;

/// What the fleet tells the daemon, from the thread that did the work.
#[derive(Debug)]
pub enum FleetEvent {
    /// A plant was seen for the first time and has its adapter state, resumed at `version`
    /// (0: from the model file). Comes before any other event of the plant.
    Joined {
        /// The plant.
        plant: PlantId,
        /// The version of the weights in force.
        version: u64,
    },
    /// A plant's state could not be made (its checkpoint does not fit, say): its samples are
    /// ignored until the daemon restarts.
    Refused {
        /// The plant.
        plant: PlantId,
        /// Why.
        reason: CoreRefusal,
    },
    /// A window closed; the update is already in the plant's checkpoint.
    Update {
        /// The plant.
        plant: PlantId,
        /// The update.
        weights: Weights,
        /// The update encoded for the wire (by the worker, so encoding is parallel too).
        payload: Result<Vec<u8>, MessageError>,
        /// When the window's last sample arrived.
        arrived: Instant,
    },
    /// A sample was not used.
    Rejected {
        /// The plant.
        plant: PlantId,
        /// Why.
        rejected: Rejected,
    },
}

/// Why a [`CoreFactory`] could not make a plant's core (its checkpoint does not fit or cannot
/// be read, say), in the words the daemon logs. The factory reads files the library does not
/// know of, so the reason is its own sentence.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct CoreRefusal {
    /// What is wrong with the plant's state.
    pub reason: String,
}

impl CoreRefusal {
    /// A refusal for `reason`.
    pub fn new(reason: impl Into<String>) -> Self {
        Self { reason: reason.into() }
    }
}

impl From<CoreError> for CoreRefusal {
    fn from(e: CoreError) -> Self {
        Self::new(e.to_string())
    }
}

impl From<String> for CoreRefusal {
    fn from(reason: String) -> Self {
        Self::new(reason)
    }
}

/// Why a plant has no adapter state.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum JoinError {
    /// The factory refused the plant just now.
    #[error("{refusal}")]
    Refused {
        /// The plant.
        plant: PlantId,
        /// The factory's reason.
        refusal: CoreRefusal,
    },
    /// The plant was refused before; it stays refused until the daemon restarts.
    #[error("{plant} was refused before")]
    RefusedBefore {
        /// The plant.
        plant: PlantId,
    },
}

/// Makes a plant's core: from the model file, resumed from the plant's checkpoint if any. Its
/// error is a [`CoreRefusal`] or anything one is made from (a [`CoreError`], a sentence).
pub type CoreFactory<E = CoreRefusal> = Box<dyn Fn(&PlantId) -> Result<AdapterCore, E> + Send + Sync>;
/// Called by a worker after each update and before the update is handed out: where the daemon
/// writes the checkpoint, so that every version published is in a checkpoint first.
pub type Persist = Box<dyn Fn(&PlantId, &AdapterCore) + Send + Sync>;
/// Receives the events, on the thread that made them: joins and refusals on the submitting
/// thread, updates and rejections on a worker, which holds no lock then and may wait.
pub type EventSink = Box<dyn Fn(FleetEvent) + Send + Sync>;

/// Sizes of the fleet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FleetSettings {
    /// Worker threads solving windows (at least 1).
    pub workers: usize,
    /// Samples an inbox holds before `submit` waits (at least 1).
    pub backlog: usize,
}

/// A snapshot of the fleet's counters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetStats {
    /// Plants with an adapter state.
    pub plants: usize,
    /// Plants refused.
    pub refused: usize,
    /// Payloads submitted, refused plants' included.
    pub received: u64,
    /// Samples waiting for a worker.
    pub backlog: u64,
    /// Windows closed (updates handed out).
    pub windows: u64,
    /// Median, 99th percentile and largest of the latencies recorded (ms), over the last
    /// 10 000; `None` before the first.
    pub latency_ms: Option<[f64; 3]>,
}

struct Inbox {
    items: VecDeque<(Vec<u8>, Instant)>,
    scheduled: bool,
}

struct Slot {
    plant: PlantId,
    inbox: Mutex<Inbox>,
    space: Condvar,
    core: Mutex<AdapterCore>,
}

enum Entry {
    Served(Arc<Slot>),
    Refused,
}

struct Ready {
    queue: VecDeque<Arc<Slot>>,
    stopping: bool,
}

struct Shared {
    plants: RwLock<HashMap<PlantId, Entry>>,
    ready: Mutex<Ready>,
    work: Condvar,
    factory: CoreFactory,
    persist: Persist,
    sink: EventSink,
    backlog: usize,
    stopped: AtomicBool,
    received: AtomicU64,
    queued: AtomicU64,
    windows: AtomicU64,
    latencies: Mutex<VecDeque<f64>>,
}

/// The fleet; see the module documentation.
pub struct Fleet {
    shared: Arc<Shared>,
    workers: Mutex<Vec<JoinHandle<()>>>,
}

impl std::fmt::Debug for Fleet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fleet").field("stats", &self.stats()).finish()
    }
}

/// A lock that a panicked holder did not make useless: the data behind these locks is left
/// consistent between statements.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Fleet {
    /// Starts the workers.
    pub fn new<E>(settings: FleetSettings, factory: CoreFactory<E>, persist: Persist, sink: EventSink) -> Self
    where
        E: Into<CoreRefusal> + 'static,
    {
        let factory: CoreFactory = Box::new(move |plant| factory(plant).map_err(Into::into));
        let shared = Arc::new(Shared {
            plants: RwLock::new(HashMap::new()),
            ready: Mutex::new(Ready { queue: VecDeque::new(), stopping: false }),
            work: Condvar::new(),
            factory,
            persist,
            sink,
            backlog: settings.backlog.max(1),
            stopped: AtomicBool::new(false),
            received: AtomicU64::new(0),
            queued: AtomicU64::new(0),
            windows: AtomicU64::new(0),
            latencies: Mutex::new(VecDeque::new()),
        });
        let workers = (0..settings.workers.max(1))
            .map(|i| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("adapter-worker-{i}"))
                    .spawn(move || work(&shared))
                    .expect("cannot start a worker thread")
            })
            .collect();
        Self { shared, workers: Mutex::new(workers) }
    }

    /// Makes a plant's state now rather than at its first sample (the daemon does so for a plant
    /// named on its command line, so that a checkpoint that does not fit fails the start).
    ///
    /// # Errors
    /// [`JoinError::Refused`] with the factory's reason, the plant then refused;
    /// [`JoinError::RefusedBefore`] for a plant refused earlier.
    pub fn join(&self, plant: &PlantId) -> Result<u64, JoinError> {
        let slot = self.slot(plant)?;
        let version = lock(&slot.core).version();
        Ok(version)
    }

    /// Hands a plant's io payload to the workers, making the plant's state at its first payload.
    /// Waits while the plant's inbox is full. Returns false if the payload was dropped: the
    /// plant is refused, or the fleet has stopped.
    pub fn submit(&self, plant: &PlantId, payload: Vec<u8>, arrived: Instant) -> bool {
        self.shared.received.fetch_add(1, Ordering::Relaxed);
        if self.shared.stopped.load(Ordering::Acquire) {
            return false;
        }
        let Ok(slot) = self.slot(plant) else { return false };
        let mut inbox = lock(&slot.inbox);
        while inbox.items.len() >= self.shared.backlog {
            if self.shared.stopped.load(Ordering::Acquire) {
                return false;
            }
            let (guard, _) = slot
                .space
                .wait_timeout(inbox, Duration::from_millis(100))
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            inbox = guard;
        }
        inbox.items.push_back((payload, arrived));
        self.shared.queued.fetch_add(1, Ordering::Relaxed);
        if !inbox.scheduled {
            inbox.scheduled = true;
            drop(inbox);
            lock(&self.shared.ready).queue.push_back(slot);
            self.shared.work.notify_one();
        }
        true
    }

    /// The plant's slot, made if new.
    fn slot(&self, plant: &PlantId) -> Result<Arc<Slot>, JoinError> {
        let plants = self.shared.plants.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(entry) = plants.get(plant) {
            return match entry {
                Entry::Served(slot) => Ok(Arc::clone(slot)),
                Entry::Refused => Err(JoinError::RefusedBefore { plant: plant.clone() }),
            };
        }
        drop(plants);
        let mut plants = self.shared.plants.write().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(entry) = plants.get(plant) {
            return match entry {
                Entry::Served(slot) => Ok(Arc::clone(slot)),
                Entry::Refused => Err(JoinError::RefusedBefore { plant: plant.clone() }),
            };
        }
        match (self.shared.factory)(plant) {
            Ok(core) => {
                let version = core.version();
                let slot = Arc::new(Slot {
                    plant: plant.clone(),
                    inbox: Mutex::new(Inbox { items: VecDeque::new(), scheduled: false }),
                    space: Condvar::new(),
                    core: Mutex::new(core),
                });
                plants.insert(plant.clone(), Entry::Served(Arc::clone(&slot)));
                drop(plants);
                (self.shared.sink)(FleetEvent::Joined { plant: plant.clone(), version });
                Ok(slot)
            }
            Err(refusal) => {
                plants.insert(plant.clone(), Entry::Refused);
                drop(plants);
                (self.shared.sink)(FleetEvent::Refused { plant: plant.clone(), reason: refusal.clone() });
                Err(JoinError::Refused { plant: plant.clone(), refusal })
            }
        }
    }

    /// The plants served, sorted.
    pub fn plants(&self) -> Vec<PlantId> {
        let plants = self.shared.plants.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut ids: Vec<PlantId> =
            plants.iter().filter(|(_, e)| matches!(e, Entry::Served(_))).map(|(id, _)| id.clone()).collect();
        ids.sort();
        ids
    }

    /// Runs `f` on a plant's core (waiting for a worker that is using it); `None` for a plant
    /// not served.
    pub fn with_core<R>(&self, plant: &PlantId, f: impl FnOnce(&AdapterCore) -> R) -> Option<R> {
        let plants = self.shared.plants.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        let slot = match plants.get(plant)? {
            Entry::Served(slot) => Arc::clone(slot),
            Entry::Refused => return None,
        };
        drop(plants);
        let core = lock(&slot.core);
        Some(f(&core))
    }

    /// Records how long a window waited for its update to go out (the daemon measures it when
    /// the update is published).
    pub fn record_latency(&self, latency: Duration) {
        let mut kept = lock(&self.shared.latencies);
        if kept.len() == LATENCIES_KEPT {
            kept.pop_front();
        }
        kept.push_back(latency.as_secs_f64() * 1e3);
    }

    /// The counters now.
    pub fn stats(&self) -> FleetStats {
        let plants = self.shared.plants.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        let served = plants.values().filter(|e| matches!(e, Entry::Served(_))).count();
        let refused = plants.len() - served;
        drop(plants);
        let latencies: Vec<f64> = lock(&self.shared.latencies).iter().copied().collect();
        let latency_ms = (!latencies.is_empty()).then(|| percentiles(&latencies, [0.5, 0.99, 1.0]));
        FleetStats {
            plants: served,
            refused,
            received: self.shared.received.load(Ordering::Relaxed),
            backlog: self.shared.queued.load(Ordering::Relaxed),
            windows: self.shared.windows.load(Ordering::Relaxed),
            latency_ms,
        }
    }

    /// Lets the workers finish every sample already submitted, then stops them. Later
    /// payloads are dropped. Call it once nothing submits any more (the daemon undeclares its
    /// subscriber first).
    pub fn shutdown(&self) {
        lock(&self.shared.ready).stopping = true;
        self.shared.work.notify_all();
        for worker in lock(&self.workers).drain(..) {
            let _ = worker.join();
        }
        self.shared.stopped.store(true, Ordering::Release);
    }
}

impl Drop for Fleet {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// A worker: takes the next plant with samples waiting, handles them, and again, until the
/// fleet stops and no plant has samples waiting.
fn work(shared: &Shared) {
    loop {
        let slot = {
            let mut ready = lock(&shared.ready);
            loop {
                if let Some(slot) = ready.queue.pop_front() {
                    break slot;
                }
                if ready.stopping {
                    return;
                }
                ready = shared.work.wait(ready).unwrap_or_else(std::sync::PoisonError::into_inner);
            }
        };
        let batch: Vec<(Vec<u8>, Instant)> = {
            let mut inbox = lock(&slot.inbox);
            let n = inbox.items.len().min(BATCH);
            inbox.items.drain(..n).collect()
        };
        slot.space.notify_all();
        shared.queued.fetch_sub(batch.len() as u64, Ordering::Relaxed);
        let mut events = Vec::new();
        {
            let mut core = lock(&slot.core);
            for (payload, arrived) in batch {
                match core.handle_payload(&payload) {
                    Ok(Some(weights)) => {
                        (shared.persist)(&slot.plant, &core);
                        shared.windows.fetch_add(1, Ordering::Relaxed);
                        let payload = encode(&weights);
                        events.push(FleetEvent::Update {
                            plant: slot.plant.clone(),
                            weights,
                            payload,
                            arrived,
                        });
                    }
                    Ok(None) => {}
                    Err(rejected) => {
                        events.push(FleetEvent::Rejected { plant: slot.plant.clone(), rejected })
                    }
                }
            }
        }
        // Out of the core's lock: the sink may wait (for the daemon to publish), and the daemon
        // may want the core meanwhile (for the metrics).
        for event in events {
            (shared.sink)(event);
        }
        let mut inbox = lock(&slot.inbox);
        if inbox.items.is_empty() {
            inbox.items.shrink_to(IDLE_INBOX_CAPACITY);
            inbox.scheduled = false;
        } else {
            // More are waiting: to the back of the queue, behind the plants already waiting.
            drop(inbox);
            lock(&shared.ready).queue.push_back(slot);
            shared.work.notify_one();
        }
    }
}

#[cfg(test)]
#[path = "fleet_tests.rs"]
mod tests;
