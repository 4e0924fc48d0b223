// Batched best-matching-unit search: many queries against one network.
//
// Every vector is prepared as the CPU search prepares it (the reference
// distance collapses the K+1 rows to sum_k a_k W_k; the paper's squared
// distance concatenates sqrt(a_k) W_k), so the distance here is a plain
// squared Euclidean one. One invocation per query; a workgroup of 64
// queries walks the neurons in tiles of 32, loading each tile into
// workgroup memory 64 dimensions at a time, so a weight is read from
// global memory once per 64 queries.
//
// One dispatch covers the neurons first..end; the host dispatches range
// after range, and each carries on from the best two the previous range
// left in `results` (a long network in one dispatch would outlast a
// driver's loop or time limits). Distances are reported squared; the host
// takes the square roots where the measure needs them.

struct Params {
    dim: u32,        // values per prepared vector
    end: u32,        // one past the last neuron of this dispatch's range
    queries: u32,    // queries in `queries`
    first: u32,      // the range's first neuron (0: start afresh)
}

struct Winners {
    b: u32,
    s: u32,
    d_b: f32,
    d_s: f32,
}

const TILE_N: u32 = 32u;
const TILE_D: u32 = 64u;
const GROUP: u32 = 64u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> weights: array<f32>;
@group(0) @binding(2) var<storage, read> queries: array<f32>;
@group(0) @binding(3) var<storage, read_write> results: array<Winners>;

var<workgroup> tile: array<f32, 2048>; // TILE_N x TILE_D

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(local_invocation_index) lid: u32) {
    let q = gid.x;
    let live = q < params.queries;
    let dim = params.dim;
    var best = 0xffffffffu;
    var second = 0xffffffffu;
    var d_best = 3.4e38;
    var d_second = 3.4e38;
    if (live && params.first > 0u) {
        let carried = results[q];
        best = carried.b;
        second = carried.s;
        d_best = carried.d_b;
        d_second = carried.d_s;
    }
    var acc: array<f32, 32>;
    for (var base = params.first; base < params.end; base += TILE_N) {
        for (var k = 0u; k < TILE_N; k++) {
            acc[k] = 0.0;
        }
        for (var d0 = 0u; d0 < dim; d0 += TILE_D) {
            // Cooperative load: 2048 values by 64 invocations.
            for (var t = lid; t < TILE_N * TILE_D; t += GROUP) {
                let n = base + t / TILE_D;
                let d = d0 + t % TILE_D;
                var v = 0.0;
                if (n < params.end && d < dim) {
                    v = weights[n * dim + d];
                }
                tile[t] = v;
            }
            workgroupBarrier();
            if (live) {
                let span = min(TILE_D, dim - d0);
                for (var d = 0u; d < span; d++) {
                    let x = queries[q * dim + d0 + d];
                    for (var k = 0u; k < TILE_N; k++) {
                        let diff = x - tile[k * TILE_D + d];
                        acc[k] = fma(diff, diff, acc[k]);
                    }
                }
            }
            workgroupBarrier();
        }
        if (live) {
            let count = min(TILE_N, params.end - base);
            for (var k = 0u; k < count; k++) {
                let key = acc[k];
                let n = base + k;
                // Ties go to the lower index: only a smaller key displaces.
                if (key < d_second) {
                    if (key < d_best) {
                        second = best;
                        d_second = d_best;
                        best = n;
                        d_best = key;
                    } else {
                        second = n;
                        d_second = key;
                    }
                }
            }
        }
    }
    if (live) {
        var r: Winners;
        r.b = best;
        r.s = second;
        r.d_b = d_best;
        r.d_s = d_second;
        results[q] = r;
    }
}
