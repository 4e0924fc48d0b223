//! Crowds of concurrent sessions, start to finish: 1,000 and 10,000
//! sessions (each a new simulated participant with an introduction of 4
//! chunks and one negotiation with a robot of No Core, patient-excitatory
//! or impatient-inhibitory cores, in turn), on a rayon pool of 1 and of 2
//! threads, and 100,000 on 2 threads, all through the session schedule
//! that the study runs. Run with `cargo bench --bench crowd` (the 100,000
//! take several minutes and about 17 GiB: `cargo bench --bench crowd --
//! crowd_1_thread crowd_2_threads` leaves them out, `-- crowd_100000` runs
//! them alone).
//!
//! Besides divan's times, each run prints its session-chunks per second,
//! and each crowd the heap it holds per session: live bytes once all
//! sessions are built, and the peak while they run (a counting allocator
//! wraps the system's). The speed-up from 1 to 2 threads is the ratio of
//! the two runs' times. `-- crowd_census` plays 10,000 sessions up to the
//! chunk of their largest heap and itemises what a session holds there
//! (its memory's, mood's and cores' neurons and buffers, its sample
//! queues, its entities).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use affcore::experiments::crowd::{CrowdSpec, Shard, build_crowd, play_crowd};
use affcore::experiments::mood::ExperimentNetworks;
use affcore_components::negotiation::PlainActor;
use affcore_components::perception::FeatureSpace;
use divan::Bencher;

#[path = "common/mod.rs"]
mod common;

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call forwards to the system allocator unchanged; the
// counters only observe sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(live, Ordering::Relaxed);
        // SAFETY: the caller's layout is passed on as it came.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: `ptr` came from `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            let live = LIVE.fetch_add(new_size - layout.size(), Ordering::Relaxed)
                + (new_size - layout.size());
            PEAK.fetch_max(live, Ordering::Relaxed);
        } else {
            LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn main() {
    affcore::engine::threads::init_threads(Some(2));
    divan::main();
}

struct Fixture {
    networks: ExperimentNetworks<f32>,
    space: Arc<FeatureSpace>,
    actor: PlainActor,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: std::sync::OnceLock<Fixture> = std::sync::OnceLock::new();
    FIXTURE.get_or_init(|| {
        let (networks, space) = common::trained_networks();
        // An untrained actor through the policy file, as a run loads one.
        let device = affcore::learning::ddpg::learning_device();
        let ddpg = affcore::learning::ddpg::Ddpg::new(Default::default());
        let path =
            std::env::temp_dir().join(format!("affcore-bench-{}.safetensors", std::process::id()));
        affcore::learning::policy_file::save(&ddpg.actor, 0.2, &path).expect("saves");
        let actor = affcore::learning::policy_file::load(&path, &device)
            .expect("loads")
            .plain;
        let _ = std::fs::remove_file(&path);
        Fixture {
            networks,
            space,
            actor,
        }
    })
}

fn spec(sessions: usize) -> CrowdSpec {
    // The introduction of 4 chunks the recorded figures were measured with.
    toml::from_str(&format!("sessions = {sessions}\nintroduction = 4\n")).expect("a crowd section")
}

/// The crowd of `spec` on the fixture's networks, every session at its start.
fn built(spec: &CrowdSpec) -> bevy_ecs::world::World {
    let f = fixture();
    build_crowd(
        spec,
        &f.networks,
        &f.space,
        &f.actor.clone().into(),
        2020,
        Shard::WHOLE,
    )
    .expect("builds")
}

fn crowd(bencher: Bencher, sessions: usize, threads: usize) {
    let spec = spec(sessions);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a pool");
    bencher
        .with_inputs(|| {
            let before = LIVE.load(Ordering::Relaxed);
            let world = built(&spec);
            let built = LIVE.load(Ordering::Relaxed).saturating_sub(before);
            PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
            (world, before, built)
        })
        .bench_local_values(|(mut world, before, built)| {
            let (records, timing) = pool
                .install(|| play_crowd::<f32>(&mut world, &spec, |_| {}))
                .expect("plays");
            let peak = PEAK.load(Ordering::Relaxed).saturating_sub(before);
            eprintln!(
                "crowd {sessions} sessions, {threads} thread(s): {} session-chunks in {:.2} s = \
                 {:.0} session-chunks/s; heap per session {:.1} KiB built, {:.1} KiB at peak",
                timing.session_chunks,
                timing.seconds,
                timing.session_chunks as f64 / timing.seconds,
                built as f64 / sessions as f64 / 1024.0,
                peak as f64 / sessions as f64 / 1024.0,
            );
            (records, world)
        });
}

/// A session's networks at the census: mean neurons, mean edges a neuron
/// (the BMU's neighbours an adaptation moves), and the mood's samples a
/// chunk.
struct Census {
    memory_neurons: f64,
    memory_degree: f64,
    mood_neurons: f64,
    mood_degree: f64,
    mood_samples: f64,
}

/// The floating-point operations (f32, f64) and the bytes of session state
/// from memory that one session-chunk of the model needs: the feature (the
/// mixing, 200 tanh of about 40 operations, 48 cos and 200 normal draws of
/// about 20 and 5, in f64); the Perception-GWR's two nearest of `p`
/// neurons (2 p 200); the memory's two samples, each its global context
/// (10 x 200 x 3), the query's collapse (11 x 200 x 2), the search on
/// collapsed rows (3 x 200 a neuron) and the BMU's and its neighbours'
/// adaptation and re-collapse (11 x 200 x 5 each); the readout of the
/// neurons the chunk moved (4 x 200 each, f64: the others' are kept); the
/// mood's samples, each the same for 2-d rows. Bytes: the memory's
/// collapsed rows, the rows of the distinct neurons the chunk moved
/// (`moved`, counted by [`replay`]) read and written back once, the
/// pre-update copy of the BMU written and read; the mood's and the cores'
/// networks read once.
fn floor_work(c: &Census, p: f64, moved_in_chunk: f64) -> (f64, f64, f64) {
    let moved = 1.0 + c.memory_degree;
    let memory_sample = 10.0 * 200.0 * 3.0
        + 11.0 * 200.0 * 2.0
        + c.memory_neurons * 200.0 * 3.0
        + moved * 11.0 * 200.0 * 5.0;
    let mood_sample = 10.0 * 2.0 * 3.0
        + 11.0 * 2.0 * 2.0
        + c.mood_neurons * 2.0 * 3.0
        + (1.0 + c.mood_degree) * 11.0 * 2.0 * 5.0;
    let f32_ops = 2.0 * p * 200.0 + 2.0 * memory_sample + c.mood_samples * mood_sample;
    let f64_ops = 200.0 * 48.0 * 2.0
        + 200.0 * 40.0
        + 48.0 * 20.0
        + 200.0 * 5.0
        + moved_in_chunk * 200.0 * 4.0;
    let row = 11.0 * 200.0 * 4.0;
    let bytes = c.memory_neurons * 200.0 * 4.0
        + moved_in_chunk * row * 2.0
        + row * 2.0
        + c.mood_neurons * 24.0 * 4.0 * 2.0
        + 4.0 * 1024.0;
    (f32_ops, f64_ops, bytes)
}

/// The streaming read bandwidth of `threads` threads at once, each
/// summing its own 1 GiB as [`read_bandwidth`] does (their best passes,
/// added), bytes a second.
fn read_bandwidth_of(threads: usize) -> f64 {
    let each: Vec<f64> = std::thread::scope(|s| {
        let running: Vec<_> = (0..threads).map(|_| s.spawn(read_bandwidth)).collect();
        running
            .into_iter()
            .map(|t| t.join().expect("reads"))
            .collect()
    });
    each.iter().sum()
}

/// This thread's streaming read bandwidth, bytes a second: the best of
/// three sums of 1 GiB of f32 (eight chains, which the compiler
/// vectorises).
fn read_bandwidth() -> f64 {
    let data = vec![1.0f32; 1 << 28];
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let start = std::time::Instant::now();
        let mut acc = [0.0f32; 64];
        for chunk in data.chunks_exact(64) {
            for (a, &v) in acc.iter_mut().zip(chunk) {
                *a += v;
            }
        }
        std::hint::black_box(acc);
        best = best.min(start.elapsed().as_secs_f64());
    }
    (data.len() * 4) as f64 / best
}

/// What the sessions' networks hold once the crowd is over: neurons and
/// heap per session of the memories, the moods and the robots' cores, by
/// what holds it.
fn census(world: &mut bevy_ecs::world::World, sessions: usize) -> Census {
    use affcore_components::ecs::GwrNetwork;
    use affcore_components::session::{Cores, MemoryOf, MoodOf};
    use affcore_gwr::HeapBytes;
    let line = |what: &str, nets: Vec<&affcore_gwr::Network<f32>>| -> (f64, f64) {
        let mut heap = HeapBytes::default();
        let neurons: usize = nets.iter().map(|n| n.len()).sum();
        for n in &nets {
            heap += n.heap_bytes();
        }
        let per = |b: usize| b as f64 / sessions as f64 / 1024.0;
        eprintln!(
            "  {what}: {:.1} neurons a session, {:.1} KiB a session (rows {:.1}, collapsed {:.1}, \
             heads {:.1}, habituation {:.2}, labels {:.2}, edges {:.1}, other {:.2})",
            neurons as f64 / sessions as f64,
            per(heap.total()),
            per(heap.rows),
            per(heap.collapsed),
            per(heap.heads),
            per(heap.habituation),
            per(heap.labels),
            per(heap.edges),
            per(heap.other),
        );
        let edges: usize = nets.iter().map(|n| n.edge_count()).sum();
        let n = nets.len().max(1) as f64;
        (
            neurons as f64 / n,
            2.0 * edges as f64 / neurons.max(1) as f64,
        )
    };
    let mut memories = world.query::<(&MemoryOf, &GwrNetwork<f32>)>();
    let memory = line(
        "memories",
        memories
            .iter(world)
            .filter_map(|(_, n)| n.network())
            .collect(),
    );
    let mut moods = world.query::<(&MoodOf, &GwrNetwork<f32>)>();
    let mood = line(
        "moods",
        moods.iter(world).filter_map(|(_, n)| n.network()).collect(),
    );
    let mut queues = world.query::<&affcore_components::ecs::SampleQueue<f32>>();
    let queued: usize = queues.iter(world).map(|q| q.heap_bytes()).sum();
    eprintln!(
        "  sample queues: {:.1} KiB a session; entities: {:.1} a session",
        queued as f64 / sessions as f64 / 1024.0,
        world.entities().len() as f64 / sessions as f64,
    );
    let mut cores = world.query::<&Cores<f32>>();
    line(
        "cores",
        cores
            .iter(world)
            .flat_map(|c| {
                let time = c
                    .cores
                    .time_perception
                    .as_ref()
                    .map(|(_, core)| core.network());
                let social = c
                    .cores
                    .social_conditioning
                    .as_ref()
                    .map(|core| core.network());
                time.into_iter().chain(social)
            })
            .collect(),
    );
    // The mood's samples a chunk: every pass learns each present input.
    let mut fusions = world.query::<&affcore_components::session::MoodFusion>();
    let (mut samples, mut robots) = (0, 0);
    for f in fusions.iter(world) {
        let i = &f.inputs;
        let present = i.perception.len()
            + usize::from(i.memory.is_some())
            + i.social_conditioning.len()
            + i.time_perception.len();
        if present > 0 {
            samples += f.epochs * present;
            robots += 1;
        }
    }
    Census {
        memory_neurons: memory.0,
        memory_degree: memory.1,
        mood_neurons: mood.0,
        mood_degree: mood.1,
        mood_samples: samples as f64 / robots.max(1) as f64,
    }
}

/// The chunk at which the census stopped, learned again World-free on
/// copies of the sessions' networks with the inputs the World queued for it
/// (each user's two Perception-GWR winners, each robot's mood inputs for
/// every pass), one session after another on this thread: the time each
/// part takes, and how many of a memory's neurons the chunk moved.
struct Replay {
    /// Seconds a session-chunk: the memories' learning, the moods', the
    /// memories' readouts (every neuron's, and the kept ones'
    /// [`MemoryReadout`] brings up to date, as the World reads them).
    memory: f64,
    mood: f64,
    readout: f64,
    readout_kept: f64,
    /// A memory's sample: seconds from memory (the sessions in turn) and
    /// in cache (16 memories, each learning its chunk again and again).
    memory_sample: f64,
    memory_sample_in_cache: f64,
    memory_samples: f64,
    /// Distinct memory neurons whose rows the chunk changed (inserted ones
    /// included), over the memories whose chunk removed none.
    memory_moved: f64,
}

fn replay(world: &mut bevy_ecs::world::World) -> Replay {
    use affcore_components::ecs::GwrNetwork;
    use affcore_components::memory::{MemoryReadout, memory_affect};
    use affcore_components::session::{MemoryOf, MoodFusion, MoodOf, Perceiver, Perception};
    use affcore_gwr::Network;
    use std::time::Instant;
    let dim = world.resource::<Perceiver<f32>>().model.network.dim();
    let model = world.resource::<Perceiver<f32>>().model.clone();
    let readout = &model.readout;
    let mut memories = world.query::<(&MemoryOf, &GwrNetwork<f32>)>();
    let mut chunks: Vec<(Network<f32>, Vec<f32>)> = memories
        .iter(world)
        .filter_map(|(of, n)| {
            let inputs = world
                .get::<Perception<f32>>(of.0)?
                .percept
                .prototypes
                .clone();
            Some((n.network()?.clone(), inputs))
        })
        .filter(|(_, inputs)| !inputs.is_empty())
        .collect();
    let before: Vec<Network<f32>> = chunks.iter().map(|(n, _)| n.clone()).collect();
    // The neuron readouts each user keeps, as they stood before the chunk.
    let mut kept: Vec<MemoryReadout> = chunks
        .iter()
        .map(|(n, _)| {
            let mut kept = MemoryReadout::default();
            kept.affect(n, &model);
            kept
        })
        .collect();
    let mut g = Vec::new();
    let learn = |net: &mut Network<f32>, inputs: &[f32], g: &mut Vec<f32>| -> usize {
        let mut removed = 0;
        for x in inputs.chunks_exact(dim) {
            removed += net.step(x, g).expect("steps").removed.len();
        }
        removed
    };
    let mut samples = 0;
    let mut removals = Vec::with_capacity(chunks.len());
    let start = Instant::now();
    for (net, inputs) in &mut chunks {
        removals.push(learn(net, inputs, &mut g));
        samples += inputs.len() / dim;
    }
    let memory_time = start.elapsed().as_secs_f64();
    let (mut moved, mut counted) = (0usize, 0usize);
    for (((after, _), before), removed) in chunks.iter().zip(&before).zip(&removals) {
        if *removed > 0 {
            continue;
        }
        let changed = (0..before.len() as u32)
            .filter(|&i| before.neuron_rows(i) != after.neuron_rows(i))
            .count();
        moved += changed + after.len() - before.len();
        counted += 1;
    }
    let start = Instant::now();
    let mut sum = 0.0;
    for (net, _) in &chunks {
        sum += memory_affect(net, readout)[0];
    }
    std::hint::black_box(sum);
    let readout_time = start.elapsed().as_secs_f64();
    let start = Instant::now();
    for ((net, _), kept) in chunks.iter().zip(&mut kept) {
        sum += kept.affect(net, &model)[0];
    }
    std::hint::black_box(sum);
    let kept_time = start.elapsed().as_secs_f64();
    // In cache: 16 memories, each learning its chunk's inputs 64 times.
    let mut warm: Vec<(Network<f32>, Vec<f32>)> = before
        .iter()
        .zip(&chunks)
        .take(16)
        .map(|(n, (_, inputs))| (n.clone(), inputs.clone()))
        .collect();
    let (mut warm_samples, rounds) = (0, 64);
    let start = Instant::now();
    for _ in 0..rounds {
        for (net, inputs) in &mut warm {
            learn(net, inputs, &mut g);
            warm_samples += inputs.len() / dim;
        }
    }
    let warm_time = start.elapsed().as_secs_f64();
    let mut moods = world.query::<(&MoodOf, &GwrNetwork<f32>)>();
    let mut mood_chunks: Vec<(Network<f32>, Vec<f32>)> = moods
        .iter(world)
        .filter_map(|(of, n)| {
            let f = world.get::<MoodFusion>(of.0)?;
            let pass: Vec<f32> = f
                .inputs
                .ordered(f.order)
                .flat_map(|av| av.map(|v| v as f32))
                .collect();
            Some((n.network()?.clone(), pass.repeat(f.epochs)))
        })
        .filter(|(_, inputs)| !inputs.is_empty())
        .collect();
    let start = Instant::now();
    for (net, inputs) in &mut mood_chunks {
        for x in inputs.chunks_exact(2) {
            net.step(x, &mut g).expect("steps");
        }
    }
    let mood_time = start.elapsed().as_secs_f64();
    let sessions = chunks.len().max(1) as f64;
    Replay {
        memory: memory_time / sessions,
        mood: mood_time / mood_chunks.len().max(1) as f64,
        readout: readout_time / sessions,
        readout_kept: kept_time / sessions,
        memory_sample: memory_time / samples.max(1) as f64,
        memory_sample_in_cache: warm_time / warm_samples.max(1) as f64,
        memory_samples: samples as f64 / sessions,
        memory_moved: moved as f64 / counted.max(1) as f64,
    }
}

/// What a session holds at the crowd's peak: the crowd played once with
/// the live heap read after every chunk, then again up to the chunk of the
/// largest heap (stopped there as a signal stops a run), and the sessions'
/// networks counted.
#[divan::bench(args = [10000], sample_count = 1, sample_size = 1)]
fn crowd_census(bencher: Bencher, sessions: usize) {
    let spec = spec(sessions);
    let build = || built(&spec);
    bencher.bench_local(|| {
        let before = LIVE.load(Ordering::Relaxed);
        let mut world = build();
        let mut heap = Vec::new();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("a pool");
        let (_, timing) = one
            .install(|| {
                play_crowd::<f32>(&mut world, &spec, |_| {
                    heap.push(LIVE.load(Ordering::Relaxed).saturating_sub(before));
                })
            })
            .expect("plays");
        drop(world);
        let (peak_chunk, peak) = heap
            .iter()
            .copied()
            .enumerate()
            .max_by_key(|&(_, b)| b)
            .expect("a chunk");
        let before = LIVE.load(Ordering::Relaxed);
        let mut world = build();
        let stopped = play_crowd::<f32>(&mut world, &spec, |tick| {
            if tick.chunk == peak_chunk {
                affcore::stop::request(15);
            }
        });
        affcore::stop::clear();
        assert!(stopped.is_err(), "the crowd stops at its peak chunk");
        let live = LIVE.load(Ordering::Relaxed).saturating_sub(before);
        eprintln!(
            "crowd {sessions} sessions at chunk {peak_chunk}, its largest heap: {:.1} KiB a \
             session ({:.1} KiB live when stopped there)",
            peak as f64 / sessions as f64 / 1024.0,
            live as f64 / sessions as f64 / 1024.0,
        );
        let c = census(&mut world, sessions);
        let r = replay(&mut world);
        let p = fixture().networks.perception.network.len() as f64;
        let bandwidth = read_bandwidth();
        let bandwidth_two = read_bandwidth_of(2);
        eprintln!(
            "  reading 1 GiB: one thread {:.1} GB/s; two threads at once {:.1} GB/s together",
            bandwidth / 1e9,
            bandwidth_two / 1e9
        );
        // One core's peak: two 512-bit FMA pipes, 64 f32 or 32 f64
        // operations a cycle, at the clock /proc/cpuinfo gives.
        let hz = cpu_hz();
        let taken = timing.seconds / timing.session_chunks as f64;
        eprintln!(
            "  mood samples a chunk {:.1}; memory neighbours {:.2}, mood neighbours {:.2}",
            c.mood_samples, c.memory_degree, c.mood_degree
        );
        let row = 11.0 * 200.0 * 4.0;
        eprintln!(
            "  the chunk learned again World-free, one session after another: memories {:.2} us \
             a session-chunk ({:.2} samples of {:.2} us; {:.2} us on 16 memories in cache; \
             {:.2} neurons moved, {:.1} KiB of rows read and written back, {:.2} us at {:.1} \
             GB/s), moods {:.2} us, memory readouts {:.2} us (every neuron's {:.2} us); the rest \
             of the chunk {:.2} us",
            r.memory * 1e6,
            r.memory_samples,
            r.memory_sample * 1e6,
            r.memory_sample_in_cache * 1e6,
            r.memory_moved,
            r.memory_moved * row * 2.0 / 1024.0,
            r.memory_moved * row * 2.0 / bandwidth * 1e6,
            bandwidth / 1e9,
            r.mood * 1e6,
            r.readout_kept * 1e6,
            r.readout * 1e6,
            (taken - r.memory - r.mood - r.readout_kept) * 1e6,
        );
        for (what, neurons) in [("this crowd's", p), ("the paper's", 458.0)] {
            let (f32_ops, f64_ops, bytes) = floor_work(&c, neurons, r.memory_moved);
            let compute = f32_ops / (64.0 * hz) + f64_ops / (32.0 * hz);
            let memory = bytes / bandwidth;
            let floor = compute.max(memory);
            eprintln!(
                "  floor with {what} Perception-GWR ({neurons} neurons): {:.0} f32 and {:.0} f64 \
                 operations, {:.1} KiB of state a session-chunk; {:.2} us computing at {:.2} \
                 GHz, {:.2} us reading at {:.1} GB/s: {:.2} us; one thread took {:.2} us \
                 ({:.1}x the floor)",
                f32_ops,
                f64_ops,
                bytes / 1024.0,
                compute * 1e6,
                hz / 1e9,
                memory * 1e6,
                bandwidth / 1e9,
                floor * 1e6,
                taken * 1e6,
                taken / floor,
            );
        }
    });
}

/// The first CPU's clock from /proc/cpuinfo (2.6 GHz where it cannot be
/// read).
fn cpu_hz() -> f64 {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("cpu MHz"))
                .and_then(|l| l.split(':').nth(1))
                .and_then(|v| v.trim().parse::<f64>().ok())
        })
        .map_or(2.6e9, |mhz| mhz * 1e6)
}

#[divan::bench(args = [1000, 10000], sample_count = 1, sample_size = 1)]
fn crowd_1_thread(bencher: Bencher, sessions: usize) {
    crowd(bencher, sessions, 1);
}

#[divan::bench(args = [1000, 10000], sample_count = 1, sample_size = 1)]
fn crowd_2_threads(bencher: Bencher, sessions: usize) {
    crowd(bencher, sessions, 2);
}

/// 100,000 sessions on 2 threads: several minutes and about 17 GiB.
#[divan::bench(sample_count = 1, sample_size = 1)]
fn crowd_100000(bencher: Bencher) {
    crowd(bencher, 100_000, 2);
}
