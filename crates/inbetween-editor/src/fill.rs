//! The live fill: a worker thread that runs the chosen interpolators and FK off the UI thread,
//! and looks up and loads the learned model for a new document ([`ModelStatus`]).
//!
//! A fill completes partial keys from each joint's own keys and takes each interval's frames from
//! that interval's method (`method_to_next`, else the document's), through the core's
//! [`fill_mixed`]: the learned model runs only when some interval asks for it.
//!
//! The app sends a [`FillRequest`] whenever the document's revision moves; the worker drains
//! its queue and computes only the newest request (older ones are stale by then), sends back a
//! [`FillResult`] and wakes the UI with `request_repaint`; the app hands the result to
//! [`Document::accept_fill`](crate::document::Document::accept_fill), which is no edit (nothing to
//! undo). A model lookup ([`FillWorker::find_model`]) is never skipped: it comes back as a
//! [`ModelFound`].

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::thread::JoinHandle;
use std::time::Instant;

use eframe::egui;
use thiserror::Error;

use inbetween_core::contacts::{
    ContactError, ContactRange, ContactSource, ContactThresholds, DEFAULT_BLEND_FRAMES,
    WithContacts, apply_contacts,
};
use inbetween_core::interp::{InterpError, Interpolator, Lerp, fill_mixed, methods_needed};

use crate::backend::{
    Anatomy, Clip, FillMethod, GlobalMotion, Keyframes, Pcmrl, Skeleton, fk_clip, model_store,
};

/// The learned in-betweener for the open skeleton, or why there is none.
#[derive(Clone)]
pub enum ModelStatus {
    Ready {
        model: Arc<Pcmrl>,
        /// One line for the status bar: what it was trained for and on.
        summary: String,
        /// Something the user asked for that could not be had (a GPU), shown in the status bar.
        warning: Option<String>,
    },
    Missing(String),
    /// Being looked up and loaded on the fill worker.
    Loading,
}

impl std::fmt::Debug for ModelStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Ready { summary, .. } => write!(f, "Ready({summary})"),
            Self::Missing(why) => write!(f, "Missing({why})"),
            Self::Loading => write!(f, "Loading"),
        }
    }
}

impl ModelStatus {
    /// Looks for a model of `skeleton` in the model stores and loads it.
    #[must_use]
    pub fn find(skeleton: &Skeleton) -> Self {
        Self::find_in(skeleton, &model_store::stores())
    }

    /// [`Self::find`] in `stores`, on the device `INBETWEEN_DEVICE` names.
    #[must_use]
    pub fn find_in(skeleton: &Skeleton, stores: &[PathBuf]) -> Self {
        Self::find_on(skeleton, stores, inbetween_learn::Compute::from_env())
    }

    /// [`Self::find_in`] on `compute` (as read from `INBETWEEN_DEVICE`, or why it could not be).
    #[must_use]
    pub fn find_on(
        skeleton: &Skeleton,
        stores: &[PathBuf],
        compute: Result<inbetween_learn::Compute, inbetween_learn::DeviceError>,
    ) -> Self {
        let Some(found) = model_store::find_model(skeleton, stores) else {
            return Self::Missing(
                "no PC-MRL model for this skeleton yet: Adapt to this character trains one".into(),
            );
        };
        // INBETWEEN_DEVICE=wgpu fills on a GPU; where that cannot be had, the model fills on
        // the CPU and the status line says why (the learned fill is kept either way).
        use inbetween_learn::Compute;
        let (compute, device, warning) = match compute.and_then(|c| Ok((c, c.device()?))) {
            Ok((compute, device)) => (compute, device, None),
            Err(e) => (
                Compute::Cpu,
                inbetween_learn::device::cpu_device(),
                Some(format!(
                    "{} is ignored, the model fills on the CPU: {e}",
                    inbetween_learn::device::DEVICE_ENV
                )),
            ),
        };
        let on = if compute == Compute::Wgpu {
            " · on the GPU"
        } else {
            ""
        };
        match Pcmrl::load_on(&found.dir, &device).map(Pcmrl::for_live_fill) {
            Ok(model) => {
                let m = &found.meta;
                let data: Vec<&str> = m
                    .run
                    .sources
                    .iter()
                    .map(|s| s.rsplit('/').find(|p| !p.is_empty()).unwrap_or(s))
                    .collect();
                let ensemble = if model.members().is_empty() {
                    String::new()
                } else {
                    let presets: Vec<&str> = model
                        .members()
                        .iter()
                        .map(|x| x.config().preset.as_str())
                        .collect();
                    format!(" with {}", presets.join(", "))
                };
                let summary = format!(
                    "PC-MRL {}{ensemble}{on} · {} steps · trained for {} ({} joints{}) on {}",
                    m.config.preset,
                    m.run.step,
                    m.run.target_fingerprint,
                    m.run.target_skeleton.joints.len(),
                    if found.exact {
                        ""
                    } else {
                        ", other bone lengths"
                    },
                    data.join(", ")
                );
                Self::Ready {
                    model: Arc::new(model),
                    summary,
                    warning,
                }
            }
            Err(e) => Self::Missing(format!(
                "the PC-MRL model in {} could not be read: {e}",
                found.dir.display()
            )),
        }
    }

    #[must_use]
    pub fn model(&self) -> Option<&Arc<Pcmrl>> {
        match self {
            Self::Ready { model, .. } => Some(model),
            Self::Missing(_) | Self::Loading => None,
        }
    }
}

/// Everything one fill needs, owned, so the worker shares nothing with the UI.
#[derive(Clone, Debug)]
pub struct FillRequest {
    pub revision: u64,
    /// The document's method: that of every interval whose key names none.
    pub method: FillMethod,
    pub skeleton: Arc<Skeleton>,
    pub keys: Keyframes,
    pub fps: f32,
    /// The learned model, for the intervals filled by [`FillMethod::Pcmrl`].
    pub learned: Option<Arc<Pcmrl>>,
    /// The contact pass after the fill: `None` for none (no body, or nothing asked for).
    pub contacts: Option<ContactPass>,
}

/// What the contact pass after a fill holds: the pins, and with `auto` the feet the fill has
/// near the ground and slow (thresholds scaled for the key spacing, as `interpolate --contacts
/// auto` does).
#[derive(Clone, Debug)]
pub struct ContactPass {
    pub anatomy: Arc<Anatomy>,
    pub auto: Option<ContactThresholds>,
    pub pins: Vec<ContactRange>,
}

impl ContactPass {
    /// Holds the contacts on `clip` (a fill of `keys`); returns the ranges held.
    fn run(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        clip: &mut Clip,
    ) -> Result<Vec<ContactRange>, FillError> {
        let mut ranges = self.pins.clone();
        if let Some(t) = self.auto {
            let detector = WithContacts::new(Arc::new(Lerp))
                .with_source(ContactSource::Auto(t))
                .map_err(FillError::Detection)?;
            for r in detector.ranges(skeleton, &self.anatomy, clip, Some(keys)) {
                // A pin of the same joint wins where they overlap.
                let pinned = self
                    .pins
                    .iter()
                    .any(|p| p.joint == r.joint && p.start <= r.end && r.start <= p.end);
                if !pinned {
                    ranges.push(r);
                }
            }
        }
        apply_contacts(
            skeleton,
            &self.anatomy,
            clip,
            &ranges,
            Some(keys),
            DEFAULT_BLEND_FRAMES,
        )
        .map_err(FillError::ContactPass)?;
        Ok(ranges)
    }
}

/// Why a fill has no clip: shown in the timeline's status until a fill succeeds.
#[derive(Debug, Error, PartialEq)]
pub enum FillError {
    #[error("no model for {}", .0.label())]
    NoModel(FillMethod),
    #[error("{} fill failed: {source}", .method.label())]
    Interpolation {
        method: FillMethod,
        source: InterpError,
    },
    #[error(transparent)]
    Detection(ContactError),
    #[error("the contact pass failed: {0}")]
    ContactPass(ContactError),
}

/// The clip and its FK, or why there is none.
pub type FillOutcome = Result<(Arc<Clip>, Arc<GlobalMotion>), FillError>;

/// What came back for one request.
#[derive(Debug)]
pub struct FillResult {
    pub revision: u64,
    pub method: FillMethod,
    /// Wall-clock time of the fill and its FK.
    pub secs: f32,
    pub outcome: FillOutcome,
    /// FK of the LERP fill of the same (completed) keys, for the A/B overlay (when some interval
    /// is not LERP).
    pub lerp: Option<Arc<GlobalMotion>>,
    /// The contact ranges the pass held.
    pub contacts: Vec<ContactRange>,
    /// How much of the learned fill the floors at cubic moved toward cubic (`None` where no
    /// interval is learned).
    pub floor: Option<FloorReport>,
}

/// What the floors at cubic (by familiarity and by doubt) did to the learned intervals of one
/// fill.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorReport {
    /// Learned intervals.
    pub intervals: usize,
    /// Those the floors moved toward cubic (their keys unlike the model's training motion, or
    /// the model predicting the keys at their ends worse than cubic does).
    pub moved: usize,
    /// The learned intervals' mean share of the model's own fill (1: none moved), the fill's
    /// confidence.
    pub confidence: f32,
}

impl FloorReport {
    /// The report on the intervals of `keys` that `default` and the keys give to the learned
    /// model, from the model's own report on every interval (`None` where none is learned).
    fn of(
        reports: &[inbetween_learn::stage2::IntervalReport],
        keys: &Keyframes,
        default: FillMethod,
    ) -> Option<Self> {
        let shares: Vec<f32> = keys
            .interval_methods(default)
            .into_iter()
            .zip(reports)
            .filter(|(m, _)| m.is_learned())
            .map(|(_, r)| r.floor_share)
            .collect();
        (!shares.is_empty()).then(|| Self {
            intervals: shares.len(),
            moved: shares.iter().filter(|&&s| s > 0.0).count(),
            confidence: 1.0 - shares.iter().sum::<f32>() / shares.len() as f32,
        })
    }
}

/// A fill made already (the learned model's, with its report), handed to [`fill_mixed`] for the
/// intervals that ask for it.
struct Filled<'a> {
    name: &'a str,
    clip: Clip,
}

impl Interpolator for Filled<'_> {
    fn name(&self) -> &str {
        self.name
    }

    fn fill(&self, _: &Skeleton, _: &Keyframes, _: usize, _: f32) -> Result<Clip, InterpError> {
        Ok(self.clip.clone())
    }
}

/// Runs one request on the calling thread.
#[must_use]
pub fn run_fill(req: &FillRequest) -> FillResult {
    let start = Instant::now();
    // The keys as the fill completes them: the contact pass and the A/B LERP start from them too.
    let keys = req.keys.whole_poses(req.method);
    let as_fill_error = |source| match source {
        InterpError::Unavailable { method } => FillError::NoModel(method),
        source => FillError::Interpolation {
            method: req.method,
            source,
        },
    };
    // The learned model fills once, with its report on each interval, when some interval is
    // learned; its confidence needs a floor that can move an interval.
    let needed = methods_needed(&keys, req.method);
    let learned = req
        .learned
        .as_deref()
        .filter(|_| needed.iter().any(|m| m.is_learned()))
        .map(|model| {
            let (clip, reports) =
                model.fill_reported(&req.skeleton, &keys, keys.frames(), req.fps)?;
            let floor = model
                .has_floor()
                .then(|| FloorReport::of(&reports, &keys, req.method))
                .flatten();
            let name = model.name();
            Ok((Filled { name, clip }, floor))
        })
        .transpose();
    let floor = learned.as_ref().ok().and_then(|l| l.as_ref()?.1);
    let learned = learned.map(|l| l.map(|(filled, _)| filled));
    let mut contacts = Vec::new();
    let outcome = learned
        .and_then(|learned| {
            let lookup = |m: FillMethod| {
                m.interpolator().or(learned
                    .as_ref()
                    .filter(|_| m.is_learned())
                    .map(|l| l as &dyn Interpolator))
            };
            fill_mixed(
                &req.skeleton,
                &keys,
                keys.frames(),
                req.fps,
                req.method,
                lookup,
            )
        })
        .map_err(as_fill_error)
        .and_then(|mut clip| {
            if let Some(pass) = &req.contacts {
                contacts = pass.run(&req.skeleton, &keys, &mut clip)?;
            }
            let global = fk_clip(&req.skeleton, &clip);
            Ok((Arc::new(clip), Arc::new(global)))
        });
    let floor = floor.filter(|_| outcome.is_ok());
    let secs = start.elapsed().as_secs_f32();
    // LERP of the same keys for the A/B view (about 0.1 ms for 128 frames; not in `secs`).
    let lerp = (needed != [FillMethod::Lerp])
        .then(|| Lerp.fill(&req.skeleton, &keys, keys.frames(), req.fps))
        .and_then(Result::ok)
        .map(|clip| Arc::new(fk_clip(&req.skeleton, &clip)));
    FillResult {
        revision: req.revision,
        method: req.method,
        secs,
        outcome,
        lerp,
        contacts,
        floor,
    }
}

/// The model found (or not) for a document's skeleton.
#[derive(Clone, Debug)]
pub struct ModelFound {
    /// The document it was looked up for ([`crate::Document::id`]).
    pub document: u64,
    pub status: ModelStatus,
}

enum Job {
    Fill(FillRequest),
    FindModel {
        document: u64,
        skeleton: Arc<Skeleton>,
        stores: Vec<PathBuf>,
    },
}

/// A background thread that fills and loads models on request.
pub struct FillWorker {
    requests: Option<Sender<Job>>,
    results: Receiver<FillResult>,
    models: Receiver<ModelFound>,
    thread: Option<JoinHandle<()>>,
}

impl FillWorker {
    /// Starts the thread; `repaint` is woken whenever a result is ready.
    #[must_use]
    pub fn spawn(repaint: egui::Context) -> Self {
        let (req_tx, req_rx) = channel::<Job>();
        let (res_tx, res_rx) = channel::<FillResult>();
        let (model_tx, model_rx) = channel::<ModelFound>();
        let thread = std::thread::Builder::new()
            .name("inbetween-fill".into())
            .spawn(move || {
                while let Ok(job) = req_rx.recv() {
                    // Every model lookup, in order; of the fills only the newest.
                    let mut fill = None;
                    let mut pending = Some(job);
                    loop {
                        match pending.take() {
                            Some(Job::Fill(req)) => fill = Some(req),
                            Some(Job::FindModel {
                                document,
                                skeleton,
                                stores,
                            }) => {
                                let status = ModelStatus::find_in(&skeleton, &stores);
                                if model_tx.send(ModelFound { document, status }).is_err() {
                                    return;
                                }
                                repaint.request_repaint();
                            }
                            None => {}
                        }
                        match req_rx.try_recv() {
                            Ok(next) => pending = Some(next),
                            Err(TryRecvError::Empty) => break,
                            Err(TryRecvError::Disconnected) => return,
                        }
                    }
                    let Some(req) = fill else { continue };
                    let result = run_fill(&req);
                    if res_tx.send(result).is_err() {
                        return;
                    }
                    repaint.request_repaint();
                }
            })
            .ok();
        Self {
            requests: Some(req_tx),
            results: res_rx,
            models: model_rx,
            thread,
        }
    }

    /// Queues a request (it may be skipped if a newer one follows before the worker is free).
    pub fn request(&self, req: FillRequest) {
        self.send(Job::Fill(req));
    }

    /// Queues a lookup of the model for `document`'s skeleton in `stores` (loaded if found).
    pub fn find_model(&self, document: u64, skeleton: Arc<Skeleton>, stores: Vec<PathBuf>) {
        self.send(Job::FindModel {
            document,
            skeleton,
            stores,
        });
    }

    fn send(&self, job: Job) {
        if let Some(tx) = &self.requests {
            // A send fails only when the thread is gone; `poll` then reports nothing new.
            let _ = tx.send(job);
        }
    }

    /// Models found since the last call, in order.
    #[must_use]
    pub fn poll_models(&self) -> Vec<ModelFound> {
        self.models.try_iter().collect()
    }

    /// The newest finished result, if any arrived since the last call.
    #[must_use]
    pub fn poll(&self) -> Option<FillResult> {
        self.results.try_iter().last()
    }
}

impl Drop for FillWorker {
    fn drop(&mut self) {
        self.requests = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_io::character::default_character;

    fn request(revision: u64) -> FillRequest {
        let c = default_character().expect("bundled");
        FillRequest {
            revision,
            method: FillMethod::Cubic,
            skeleton: Arc::new(c.skeleton),
            keys: c.keys,
            fps: c.fps,
            learned: None,
            contacts: None,
        }
    }

    #[test]
    fn a_gpu_that_cannot_be_had_fills_on_the_cpu_and_says_why() {
        use inbetween_learn::{Compute, DeviceError};
        let skeleton = default_character().expect("bundled").skeleton;
        let Some(store) = model_store::bundled_store() else {
            eprintln!("skipped: this build bundles no model");
            return;
        };
        let stores = [store];
        let asked = |compute| ModelStatus::find_on(&skeleton, &stores, compute);
        // What this build cannot have: a GPU without the `wgpu` feature, or a name it does not know.
        let unavailable = if Compute::Wgpu.is_built() {
            Err(DeviceError::Unknown("cuda".into()))
        } else {
            Ok(Compute::Wgpu)
        };
        match asked(unavailable) {
            ModelStatus::Ready {
                warning: Some(warning),
                ..
            } => {
                assert!(warning.contains("INBETWEEN_DEVICE"), "{warning}");
                assert!(warning.contains("CPU"), "{warning}");
            }
            other => panic!("the learned fill is kept on the CPU, not {other:?}"),
        }
        assert!(
            matches!(
                asked(Ok(Compute::Cpu)),
                ModelStatus::Ready { warning: None, .. }
            ),
            "the CPU, as asked, warns of nothing"
        );
    }

    /// The bundled model keeps a sample of its training motion, so a learned fill reports what
    /// the floor at cubic did; a cubic fill reports nothing.
    #[test]
    fn a_learned_fill_says_how_confident_it_is() {
        let Some(store) = model_store::bundled_store() else {
            eprintln!("skipped: this build bundles no model");
            return;
        };
        let mut req = request(1);
        assert_eq!(run_fill(&req).floor, None, "cubic has no floor");
        let ModelStatus::Ready { model, .. } =
            ModelStatus::find_on(&req.skeleton, &[store], Ok(inbetween_learn::Compute::Cpu))
        else {
            panic!("the bundled model fits the bundled character");
        };
        req.learned = Some(model);
        req.method = FillMethod::Pcmrl;
        let floor = run_fill(&req)
            .floor
            .expect("the bundled model keeps a sample");
        assert_eq!(floor.intervals, req.keys.len() - 1);
        assert!(floor.moved <= floor.intervals);
        assert!((0.0..=1.0).contains(&floor.confidence), "{floor:?}");
        assert_eq!(floor.moved == 0, floor.confidence == 1.0, "{floor:?}");
    }

    /// The confidence is over the learned intervals only: the floors' mean share of cubic there.
    #[test]
    fn the_confidence_is_the_learned_intervals_share_of_the_model() {
        let mut keys = request(1).keys;
        assert!(keys.len() >= 4, "the demo has {} keys", keys.len());
        let report = |floor_share| inbetween_learn::stage2::IntervalReport {
            gap: 10,
            unlikeness: None,
            doubt: Some(1.0),
            floor_share,
            cubic_share: floor_share,
        };
        let mut reports = vec![report(0.0); keys.len() - 1];
        (reports[0].floor_share, reports[1].floor_share) = (1.0, 0.5);
        let all = FloorReport::of(&reports, &keys, FillMethod::Pcmrl).expect("learned");
        assert_eq!((all.intervals, all.moved), (keys.len() - 1, 2));
        let expected = 1.0 - 1.5 / (keys.len() - 1) as f32;
        assert!((all.confidence - expected).abs() < 1e-6, "{all:?}");
        // The first interval cubic's by the animator's choice: it no longer counts.
        let first = keys.key_frames()[0];
        keys.set_method_to_next(first, Some(FillMethod::Cubic))
            .expect("a key");
        let learned = FloorReport::of(&reports, &keys, FillMethod::Pcmrl).expect("learned");
        assert_eq!((learned.intervals, learned.moved), (keys.len() - 2, 1));
        assert_eq!(FloorReport::of(&reports, &keys, FillMethod::Cubic), None);
    }

    #[test]
    fn a_pinned_foot_stays_put_after_the_fill() {
        let mut req = request(1);
        let anatomy = Arc::new(Anatomy::analyse(&req.skeleton).expect("a body"));
        let ankle = anatomy.end_effectors.left_ankle;
        let pin = ContactRange {
            joint: ankle,
            start: 10,
            end: 30,
        };
        req.contacts = Some(ContactPass {
            anatomy,
            auto: None,
            pins: vec![pin],
        });
        let result = run_fill(&req);
        assert_eq!(result.contacts, vec![pin]);
        let (_, global) = result.outcome.expect("filled");
        let at = global.frame_pos(pin.start)[ankle];
        for f in pin.start..=pin.end {
            let d = global.frame_pos(f)[ankle].distance(at);
            assert!(d < 1e-3, "frame {f}: the pinned foot moved {d} m");
        }
    }

    #[test]
    fn worker_fills_and_the_newest_request_wins() {
        let worker = FillWorker::spawn(egui::Context::default());
        for rev in 1..=5 {
            worker.request(request(rev));
        }
        let deadline = Instant::now() + std::time::Duration::from_secs(20);
        let mut newest = 0;
        while newest < 5 && Instant::now() < deadline {
            if let Some(r) = worker.poll() {
                assert!(r.revision > newest, "results arrive in order");
                newest = r.revision;
                let (clip, global) = r.outcome.expect("fill succeeds");
                assert_eq!(clip.frames(), 72);
                assert_eq!(global.frames(), 72);
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        assert_eq!(newest, 5, "the last request is always answered");
    }

    #[test]
    fn a_partial_key_gives_the_fill_a_complete_pose() {
        let mut req = request(1);
        let frames = req.keys.key_frames();
        let (a, b) = (frames[0], frames[1]);
        assert!(b > a + 2, "room for a key between {a} and {b}");
        let mid = (a + b) / 2;
        let mut pose = req.keys.get(a).expect("key").clone();
        pose.rot_local[3] = glam::Quat::from_rotation_x(0.7);
        pose.root_pos += glam::Vec3::new(5.0, 0.0, 0.0); // a placeholder: joint 0 is not keyed
        req.keys.insert_joints(mid, pose, &[3]).expect("in range");
        let r = run_fill(&req);
        let (clip, _) = r.outcome.expect("fills");
        let done = req.keys.completed_with(FillMethod::Cubic);
        assert_eq!(&clip.pose(mid), done.get(mid).expect("completed key"));
        assert_eq!(
            clip.frame_rotations(mid)[3],
            glam::Quat::from_rotation_x(0.7)
        );
        let plain = run_fill(&request(1)).outcome.expect("fills").0;
        assert_eq!(
            clip.root_positions()[mid],
            plain.root_positions()[mid],
            "the root follows its own keys, not the placeholder"
        );
    }

    #[test]
    fn an_interval_set_to_hold_holds_and_the_model_is_asked_only_where_needed() {
        let mut req = request(1);
        let frames = req.keys.key_frames();
        let (a, b) = (frames[0], frames[1]);
        req.keys
            .set_method_to_next(a, Some(FillMethod::Hold))
            .expect("key");
        let (clip, _) = run_fill(&req).outcome.expect("fills");
        let cubic = run_fill(&request(1)).outcome.expect("fills").0;
        for t in a..b {
            assert_eq!(&clip.pose(t), req.keys.get(a).expect("key"), "frame {t}");
        }
        for t in b..clip.frames() {
            assert_eq!(clip.pose(t), cubic.pose(t), "frame {t}");
        }
        // The learned method on one interval needs the model; elsewhere it is never asked for.
        req.keys
            .set_method_to_next(b, Some(FillMethod::Pcmrl))
            .expect("key");
        let err = run_fill(&req).outcome.expect_err("no model");
        assert_eq!(err, FillError::NoModel(FillMethod::Pcmrl));
        assert_eq!(err.to_string(), "no model for PC-MRL");
    }

    #[test]
    fn the_learned_method_without_a_model_is_a_message() {
        let mut req = request(1);
        req.method = FillMethod::Pcmrl;
        req.learned = None;
        let r = run_fill(&req);
        assert_eq!(
            r.outcome.expect_err("no model"),
            FillError::NoModel(FillMethod::Pcmrl)
        );
    }
}
