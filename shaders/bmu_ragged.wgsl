// Ragged batched best-matching-unit search: one query per session against
// that session's own network, every session in one dispatch (the
// per-chunk affective-memory and mood searches of a crowd).
//
// The networks' prepared vectors lie back to back in `weights`; network i
// starts at neuron `offsets[i]` and has `counts[i]` neurons (two or more),
// all of `dim` values. One invocation per session; `b` and `s` are indices
// within the session's own network.
//
// One dispatch covers neurons first..first+span of every network; the host
// dispatches range after range, each carrying on from the best two the
// previous one left in `results`. Distances are reported squared.

struct Params {
    dim: u32,
    sessions: u32,
    first: u32,   // the range's first neuron within each network (0: afresh)
    span: u32,    // neurons per range
}

struct Winners {
    b: u32,
    s: u32,
    d_b: f32,
    d_s: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> weights: array<f32>;
@group(0) @binding(2) var<storage, read> queries: array<f32>;
@group(0) @binding(3) var<storage, read> offsets: array<u32>;
@group(0) @binding(4) var<storage, read> counts: array<u32>;
@group(0) @binding(5) var<storage, read_write> results: array<Winners>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.sessions) {
        return;
    }
    let dim = params.dim;
    let start = offsets[i];
    let count = counts[i];
    var best = 0xffffffffu;
    var second = 0xffffffffu;
    var d_best = 3.4e38;
    var d_second = 3.4e38;
    if (params.first > 0u) {
        if (params.first >= count) {
            return; // this network ended in an earlier range
        }
        let carried = results[i];
        best = carried.b;
        second = carried.s;
        d_best = carried.d_b;
        d_second = carried.d_s;
    }
    let stop = min(count, params.first + params.span);
    for (var k = params.first; k < stop; k++) {
        var key = 0.0;
        let row = (start + k) * dim;
        for (var d = 0u; d < dim; d++) {
            let diff = queries[i * dim + d] - weights[row + d];
            key = fma(diff, diff, key);
        }
        if (key < d_second) {
            if (key < d_best) {
                second = best;
                d_second = d_best;
                best = k;
                d_best = key;
            } else {
                second = k;
                d_second = key;
            }
        }
    }
    var r: Winners;
    r.b = best;
    r.s = second;
    r.d_b = d_best;
    r.d_s = d_second;
    results[i] = r;
}
