//! The batched BMU search's GPU back-end: the WGSL shaders of `shaders/`
//! dispatched through wgpu.
//!
//! A [`Gpu`] is one adapter, its device and the two compiled pipelines. A
//! [`GpuIndex`] keeps one network's prepared vectors resident in a device
//! buffer: [`GpuIndex::set`] rewrites one neuron in place and
//! [`GpuIndex::push`] appends one (the buffer doubles, on the device, when it
//! is full), so a training step sends the neurons it changed and nothing
//! else. A [`RaggedIndex`] holds many small networks (one per session) in
//! fixed slots, searched with one query each in a single dispatch.
//!
//! Vectors are prepared by the CPU back-end's [`Layout`], so both back-ends
//! compare the same plain squared Euclidean distance; the shaders compute it
//! directly (no dot-product form), in their own summation order.

use std::sync::{Arc, Mutex};

use affcore_gwr::Winners;
use affcore_gwr::search::batch::Layout;
use wgpu::util::DeviceExt as _;

/// Queries per workgroup in both shaders.
const GROUP: u32 = 64;
/// Bytes of one result (`b`, `s`, `d_b`, `d_s`).
const RESULT_BYTES: u64 = 16;

/// Why the GPU back-end cannot run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter (no GPU driver, or no Vulkan/Metal/DX12 loader).
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the adapter {adapter} refused a device: {reason}")]
    Device {
        /// The adapter's description.
        adapter: String,
        /// wgpu's message.
        reason: String,
    },
    /// A buffer larger than the device allows.
    #[error("{what} needs {bytes} bytes in one buffer; this device allows {limit}")]
    TooLarge {
        /// What the buffer holds.
        what: &'static str,
        /// Its size.
        bytes: u64,
        /// The device's limit.
        limit: u64,
    },
    /// wgpu reported an error (validation, out of memory, a lost device).
    #[error("wgpu: {0}")]
    Wgpu(String),
    /// A network of fewer than two neurons, or vectors of the wrong length.
    #[error("{0}")]
    Shape(String),
}

/// One GPU adapter with its device and the compiled search pipelines.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    batch: wgpu::ComputePipeline,
    ragged: wgpu::ComputePipeline,
    /// The first error wgpu reported outside a result (validation, device
    /// loss), taken by the next call that checks.
    error: Arc<Mutex<Option<String>>>,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu")
            .field("adapter", &self.adapter())
            .finish()
    }
}

impl Gpu {
    /// Opens the most capable adapter wgpu finds (the usual `WGPU_BACKEND`,
    /// `WGPU_ADAPTER_NAME` and `WGPU_POWER_PREF` variables choose among
    /// several) with its own buffer-size limits.
    pub fn open() -> Result<Gpu, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env()
                .unwrap_or(wgpu::PowerPreference::HighPerformance),
            ..Default::default()
        };
        let adapter = bevy_tasks::block_on(instance.request_adapter(&options))
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let supported = adapter.limits();
        let required = wgpu::Limits {
            max_storage_buffer_binding_size: supported.max_storage_buffer_binding_size,
            max_buffer_size: supported.max_buffer_size,
            max_compute_workgroups_per_dimension: supported.max_compute_workgroups_per_dimension,
            max_storage_buffers_per_shader_stage: supported.max_storage_buffers_per_shader_stage,
            ..wgpu::Limits::downlevel_defaults()
        };
        let describe = describe(&info);
        let (device, queue) =
            bevy_tasks::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                label: Some("affcore BMU search"),
                required_limits: required,
                ..Default::default()
            }))
            .map_err(|e| GpuError::Device {
                adapter: describe.clone(),
                reason: e.to_string(),
            })?;
        let error = Arc::new(Mutex::new(None));
        let sink = Arc::clone(&error);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let mut slot = sink.lock().unwrap_or_else(|p| p.into_inner());
            slot.get_or_insert_with(|| e.to_string());
        }));
        let pipeline = |label: &str, source: &str| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let batch = pipeline("bmu_batch", include_str!("../../shaders/bmu_batch.wgsl"));
        let ragged = pipeline("bmu_ragged", include_str!("../../shaders/bmu_ragged.wgsl"));
        let limits = device.limits();
        let gpu = Gpu {
            device,
            queue,
            info,
            limits,
            batch,
            ragged,
            error,
        };
        gpu.check()?;
        Ok(gpu)
    }

    /// The adapter: its name, device type and back-end.
    pub fn adapter(&self) -> String {
        describe(&self.info)
    }

    /// Whether the adapter is a CPU driver (Mesa's lavapipe, SwiftShader,
    /// WARP): it runs the shaders, but no faster than the CPU back-end.
    pub fn is_cpu_driver(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// The largest buffer one binding may hold, in bytes.
    pub fn max_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }

    fn check(&self) -> Result<(), GpuError> {
        let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
        match slot.take() {
            Some(e) => Err(GpuError::Wgpu(e)),
            None => Ok(()),
        }
    }

    fn storage(&self, label: &str, bytes: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(16).next_multiple_of(16),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | extra,
            mapped_at_creation: false,
        })
    }

    fn fits(&self, what: &'static str, bytes: u64) -> Result<(), GpuError> {
        let limit = self.max_binding();
        if bytes > limit {
            return Err(GpuError::TooLarge { what, bytes, limit });
        }
        Ok(())
    }

    /// Waits for the queue and reads `bytes` of `buffer` (a MAP_READ one).
    fn read(&self, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
        let slice = buffer.slice(..bytes);
        let done = Arc::new(Mutex::new(None));
        let flag = Arc::clone(&done);
        slice.map_async(wgpu::MapMode::Read, move |r| {
            *flag.lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Wgpu(e.to_string()))?;
        self.check()?;
        let mapped = done.lock().unwrap_or_else(|p| p.into_inner()).take();
        match mapped {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(GpuError::Wgpu(e.to_string())),
            None => return Err(GpuError::Wgpu("the result buffer was never mapped".into())),
        }
        let out = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Wgpu(e.to_string()))?
            .to_vec();
        buffer.unmap();
        Ok(out)
    }

    /// Runs `pipeline` over `groups` workgroups once per entry of
    /// `chunks` (written to `buffers[0]`, the parameters, before each),
    /// with `buffers` bound in order, and reads `results` winners back,
    /// their distances as square roots unless `squared`.
    #[expect(
        clippy::too_many_arguments,
        reason = "one dispatch is a pipeline, its bindings, its chunks, its workgroups and its read-back: a struct of them would be built at its one caller and taken apart here"
    )]
    fn dispatch(
        &self,
        pipeline: &wgpu::ComputePipeline,
        buffers: &[&wgpu::Buffer],
        chunks: &[[u32; 4]],
        groups: u32,
        results: usize,
        squared: bool,
        scratch: &Scratch,
    ) -> Result<Vec<Winners<f32>>, GpuError> {
        let layout = pipeline.get_bind_group_layout(0);
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &layout,
            entries: &entries,
        });
        let bytes = results as u64 * RESULT_BYTES;
        // One submission per chunk: a parameter write lands at the start of
        // the next submission, so each dispatch sees its own range.
        for (i, chunk) in chunks.iter().enumerate() {
            self.queue
                .write_buffer(buffers[0], 0, bytemuck::cast_slice(chunk));
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &group, &[]);
                pass.dispatch_workgroups(groups, 1, 1);
            }
            if i + 1 == chunks.len() {
                encoder.copy_buffer_to_buffer(&scratch.results, 0, &scratch.readback, 0, bytes);
            }
            self.queue.submit([encoder.finish()]);
        }
        let raw = self.read(&scratch.readback, bytes)?;
        let mut found = decode(&raw);
        if !squared {
            for w in &mut found {
                w.d_b = w.d_b.sqrt();
                w.d_s = w.d_s.sqrt();
            }
        }
        Ok(found)
    }

    /// Device-to-device copy bandwidth in bytes per second: the best of
    /// `repeats` copies of a `bytes` buffer (the ceiling a search that
    /// streams its weights could reach).
    pub fn copy_bandwidth(&self, bytes: u64, repeats: usize) -> Result<f64, GpuError> {
        let bytes = bytes.min(self.max_binding()).next_multiple_of(256);
        let src = self.storage("copy source", bytes, wgpu::BufferUsages::COPY_SRC);
        let dst = self.storage("copy target", bytes, wgpu::BufferUsages::COPY_SRC);
        let probe = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("copy probe"),
            size: 16,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut best = f64::INFINITY;
        for _ in 0..repeats.max(1) {
            let start = std::time::Instant::now();
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            encoder.copy_buffer_to_buffer(&src, 0, &dst, 0, bytes);
            encoder.copy_buffer_to_buffer(&dst, 0, &probe, 0, 16);
            self.queue.submit([encoder.finish()]);
            self.read(&probe, 16)?;
            best = best.min(start.elapsed().as_secs_f64());
        }
        // A copy reads and writes every byte.
        Ok(2.0 * bytes as f64 / best)
    }
}

fn describe(info: &wgpu::AdapterInfo) -> String {
    let kind = match info.device_type {
        wgpu::DeviceType::Cpu => "CPU driver",
        wgpu::DeviceType::DiscreteGpu => "discrete GPU",
        wgpu::DeviceType::IntegratedGpu => "integrated GPU",
        wgpu::DeviceType::VirtualGpu => "virtual GPU",
        wgpu::DeviceType::Other => "other",
    };
    format!("{} ({kind}, {:?})", info.name, info.backend)
}

fn decode(raw: &[u8]) -> Vec<Winners<f32>> {
    raw.chunks_exact(RESULT_BYTES as usize)
        .map(|r| {
            let word = |i: usize| [r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]];
            Winners {
                b: u32::from_le_bytes(word(0)),
                s: u32::from_le_bytes(word(1)),
                d_b: f32::from_le_bytes(word(2)),
                d_s: f32::from_le_bytes(word(3)),
            }
        })
        .collect()
}

/// Loop iterations one invocation may run in one dispatch. Mesa's lavapipe
/// stops a shader's loops after 65,535 iterations (a guard against hangs;
/// a larger network was searched in part only, tested), and a desktop
/// driver's watchdog ends a long dispatch, so a search walks the neurons in
/// ranges, one dispatch each, carrying each query's best two from range to
/// range.
const ITERATIONS: usize = 32_768;

/// Neurons one batched dispatch covers: its loops run about
/// `p + 33 * ceil(p / 64) + 40` iterations per tile of 32 neurons.
fn batch_span(p: usize) -> usize {
    let per_tile = p + 33 * p.div_ceil(64) + 40;
    (ITERATIONS / per_tile).max(1) * 32
}

/// Neurons of each session's network one ragged dispatch covers (about
/// `p + 2` iterations each).
fn ragged_span(p: usize) -> usize {
    (ITERATIONS / (p + 2)).max(1)
}

/// Query buffers sized for one dispatch, reused between searches.
struct Scratch {
    capacity: usize,
    queries: wgpu::Buffer,
    results: wgpu::Buffer,
    readback: wgpu::Buffer,
}

impl Scratch {
    fn new(gpu: &Gpu, queries: usize, p: usize) -> Scratch {
        let results = queries as u64 * RESULT_BYTES;
        Scratch {
            capacity: queries,
            queries: gpu.storage(
                "queries",
                (queries * p * 4) as u64,
                wgpu::BufferUsages::empty(),
            ),
            results: gpu.storage("results", results, wgpu::BufferUsages::COPY_SRC),
            readback: gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: results.max(16),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        }
    }
}

/// One network's prepared vectors, resident on the device.
pub struct GpuIndex {
    gpu: Arc<Gpu>,
    layout: Layout,
    neurons: usize,
    capacity: usize,
    weights: wgpu::Buffer,
    params: wgpu::Buffer,
    scratch: Option<Scratch>,
    /// Bytes written to the device since the index was built (weights and
    /// queries), for the incremental-update accounting.
    uploaded: u64,
}

impl std::fmt::Debug for GpuIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuIndex")
            .field("neurons", &self.neurons)
            .field("capacity", &self.capacity)
            .finish()
    }
}

impl GpuIndex {
    /// Uploads `weights` (each neuron `layout.raw_len()` values), with room
    /// to grow to `capacity` neurons before the buffer is reallocated.
    pub fn new(
        gpu: Arc<Gpu>,
        layout: Layout,
        weights: &[f32],
        capacity: usize,
    ) -> Result<GpuIndex, GpuError> {
        let raw = layout.raw_len();
        let neurons = weights.len() / raw.max(1);
        if neurons < 2 || weights.len() != neurons * raw {
            return Err(GpuError::Shape(format!(
                "a GPU index needs two neurons or more of {raw} values, not {} values",
                weights.len()
            )));
        }
        let p = layout.len();
        // Room to grow, as far as one binding allows.
        let fit = (gpu.max_binding() / (p.max(1) as u64 * 4)) as usize;
        let capacity = capacity.min(fit).max(neurons);
        gpu.fits("the network's weights", (capacity * p * 4) as u64)?;
        let prepared = layout
            .prepare(weights)
            .map_err(|e| GpuError::Shape(e.to_string()))?;
        let buffer = gpu.storage(
            "weights",
            (capacity * p * 4) as u64,
            wgpu::BufferUsages::COPY_SRC,
        );
        gpu.queue
            .write_buffer(&buffer, 0, bytemuck::cast_slice(&prepared));
        let params = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        gpu.check()?;
        Ok(GpuIndex {
            gpu,
            layout,
            neurons,
            capacity,
            weights: buffer,
            params,
            scratch: None,
            uploaded: (prepared.len() * 4) as u64,
        })
    }

    /// Neurons.
    pub fn len(&self) -> usize {
        self.neurons
    }

    /// Whether there are none (never, once built).
    pub fn is_empty(&self) -> bool {
        self.neurons == 0
    }

    /// Bytes sent to the device so far (weights and queries).
    pub fn uploaded_bytes(&self) -> u64 {
        self.uploaded
    }

    /// The preparation of its vectors.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Rewrites neuron `i` (its raw rows) on the device.
    pub fn set(&mut self, i: usize, raw: &[f32]) -> Result<(), GpuError> {
        if i >= self.neurons || raw.len() != self.layout.raw_len() {
            return Err(GpuError::Shape(format!(
                "neuron {i} of {} with {} values (expected {})",
                self.neurons,
                raw.len(),
                self.layout.raw_len()
            )));
        }
        let p = self.layout.len();
        let mut v = vec![0.0f32; p];
        self.layout.prepare_into(raw, &mut v);
        self.gpu
            .queue
            .write_buffer(&self.weights, (i * p * 4) as u64, bytemuck::cast_slice(&v));
        self.uploaded += (p * 4) as u64;
        Ok(())
    }

    /// Appends a neuron; a full buffer doubles, copied on the device.
    pub fn push(&mut self, raw: &[f32]) -> Result<(), GpuError> {
        if self.neurons == self.capacity {
            let p = self.layout.len() as u64;
            let fit = (self.gpu.max_binding() / (p.max(1) * 4)) as usize;
            let capacity = (self.capacity * 2).min(fit).max(self.capacity + 1);
            self.gpu
                .fits("the network's weights", capacity as u64 * p * 4)?;
            let bigger = self.gpu.storage(
                "weights",
                capacity as u64 * p * 4,
                wgpu::BufferUsages::COPY_SRC,
            );
            let mut encoder = self
                .gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            encoder.copy_buffer_to_buffer(
                &self.weights,
                0,
                &bigger,
                0,
                self.neurons as u64 * p * 4,
            );
            self.gpu.queue.submit([encoder.finish()]);
            self.weights = bigger;
            self.capacity = capacity;
        }
        self.neurons += 1;
        self.set(self.neurons - 1, raw)
    }

    /// The winners of each raw query (K + 1 rows of dim each), in
    /// dispatches of at most `max_dispatch` queries.
    pub fn search(&mut self, raw: &[f32]) -> Result<Vec<Winners<f32>>, GpuError> {
        let prepared = self
            .layout
            .prepare(raw)
            .map_err(|e| GpuError::Shape(e.to_string()))?;
        self.search_prepared(&prepared)
    }

    /// The winners of each prepared query.
    pub fn search_prepared(&mut self, queries: &[f32]) -> Result<Vec<Winners<f32>>, GpuError> {
        let p = self.layout.len();
        let count = queries.len() / p.max(1);
        let gpu = Arc::clone(&self.gpu);
        // Dispatches small enough for the binding and the workgroup limits.
        let by_binding = (gpu.max_binding() / (p as u64 * 4)).max(1);
        let by_groups =
            u64::from(gpu.limits.max_compute_workgroups_per_dimension) * u64::from(GROUP);
        let per = by_binding.min(by_groups).min(1 << 16) as usize;
        let per = per.min(count.max(1));
        if self.scratch.as_ref().is_none_or(|s| s.capacity < per) {
            self.scratch = Some(Scratch::new(&gpu, per, p));
        }
        let mut out = Vec::with_capacity(count);
        for part in queries.chunks(per * p) {
            let n = part.len() / p;
            let Some(scratch) = self.scratch.as_ref() else {
                unreachable!("scratch buffers are made above");
            };
            gpu.queue
                .write_buffer(&scratch.queries, 0, bytemuck::cast_slice(part));
            self.uploaded += (part.len() * 4) as u64;
            let span = batch_span(p);
            let chunks: Vec<[u32; 4]> = (0..self.neurons)
                .step_by(span)
                .map(|first| {
                    let end = (first + span).min(self.neurons);
                    [p as u32, end as u32, n as u32, first as u32]
                })
                .collect();
            let groups = (n as u32).div_ceil(GROUP);
            out.extend(gpu.dispatch(
                &gpu.batch,
                &[
                    &self.params,
                    &self.weights,
                    &scratch.queries,
                    &scratch.results,
                ],
                &chunks,
                groups,
                n,
                self.layout.squared(),
                scratch,
            )?);
        }
        Ok(out)
    }
}

/// Many small networks (one per session) in fixed slots on the device, each
/// searched with its own query in one dispatch.
pub struct RaggedIndex {
    gpu: Arc<Gpu>,
    layout: Layout,
    slot: usize,
    counts: Vec<u32>,
    weights: wgpu::Buffer,
    offsets: wgpu::Buffer,
    counts_buffer: wgpu::Buffer,
    params: wgpu::Buffer,
    scratch: Scratch,
    counts_dirty: bool,
}

impl RaggedIndex {
    /// Room for `networks` networks of up to `slot` neurons each.
    pub fn new(
        gpu: Arc<Gpu>,
        layout: Layout,
        networks: usize,
        slot: usize,
    ) -> Result<RaggedIndex, GpuError> {
        let p = layout.len();
        let bytes = (networks * slot * p * 4) as u64;
        gpu.fits("the sessions' networks", bytes)?;
        let weights = gpu.storage("ragged weights", bytes, wgpu::BufferUsages::empty());
        let offsets: Vec<u32> = (0..networks).map(|i| (i * slot) as u32).collect();
        let offsets = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("offsets"),
                contents: bytemuck::cast_slice(&offsets),
                usage: wgpu::BufferUsages::STORAGE,
            });
        let counts_buffer =
            gpu.storage("counts", (networks * 4) as u64, wgpu::BufferUsages::empty());
        let params = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let scratch = Scratch::new(&gpu, networks, p);
        gpu.check()?;
        Ok(RaggedIndex {
            gpu,
            layout,
            slot,
            counts: vec![0; networks],
            weights,
            offsets,
            counts_buffer,
            params,
            scratch,
            counts_dirty: true,
        })
    }

    /// Replaces network `i` with `weights` (raw neurons, two to `slot`).
    pub fn set_network(&mut self, i: usize, weights: &[f32]) -> Result<(), GpuError> {
        let raw = self.layout.raw_len();
        let n = weights.len() / raw.max(1);
        if i >= self.counts.len() || n < 2 || n > self.slot || weights.len() != n * raw {
            return Err(GpuError::Shape(format!(
                "network {i} of {} with {} values: needs 2 to {} neurons of {raw}",
                self.counts.len(),
                weights.len(),
                self.slot
            )));
        }
        let prepared = self
            .layout
            .prepare(weights)
            .map_err(|e| GpuError::Shape(e.to_string()))?;
        let at = (i * self.slot * self.layout.len() * 4) as u64;
        self.gpu
            .queue
            .write_buffer(&self.weights, at, bytemuck::cast_slice(&prepared));
        if self.counts[i] != n as u32 {
            self.counts[i] = n as u32;
            self.counts_dirty = true;
        }
        Ok(())
    }

    /// The winners of each network's query (`queries`: one raw query per
    /// network, in network order); indices are within each network.
    pub fn search(&mut self, raw: &[f32]) -> Result<Vec<Winners<f32>>, GpuError> {
        let sessions = self.counts.len();
        if raw.len() != sessions * self.layout.raw_len() {
            return Err(GpuError::Shape(format!(
                "{} query values for {sessions} networks of {} values",
                raw.len(),
                self.layout.raw_len()
            )));
        }
        if let Some(i) = self.counts.iter().position(|&c| c < 2) {
            return Err(GpuError::Shape(format!("network {i} has not been set")));
        }
        let prepared = self
            .layout
            .prepare(raw)
            .map_err(|e| GpuError::Shape(e.to_string()))?;
        let q = &self.gpu.queue;
        if self.counts_dirty {
            q.write_buffer(&self.counts_buffer, 0, bytemuck::cast_slice(&self.counts));
            self.counts_dirty = false;
        }
        q.write_buffer(&self.scratch.queries, 0, bytemuck::cast_slice(&prepared));
        let p = self.layout.len();
        let span = ragged_span(p);
        let longest = self.counts.iter().copied().max().unwrap_or(0) as usize;
        let chunks: Vec<[u32; 4]> = (0..longest)
            .step_by(span)
            .map(|first| [p as u32, sessions as u32, first as u32, span as u32])
            .collect();
        let groups = (sessions as u32).div_ceil(GROUP);
        self.gpu.dispatch(
            &self.gpu.ragged,
            &[
                &self.params,
                &self.weights,
                &self.scratch.queries,
                &self.offsets,
                &self.counts_buffer,
                &self.scratch.results,
            ],
            &chunks,
            groups,
            sessions,
            self.layout.squared(),
            &self.scratch,
        )
    }
}
