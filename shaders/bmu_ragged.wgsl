// Ragged batched best-matching-unit search: one query per session against
// that session's own network, every session in one dispatch (the
// per-chunk affective-memory and mood searches of a crowd).
//
// The networks' prepared vectors lie back to back in `weights`; network i
// starts at neuron `offsets[i]` and has `counts[i]` neurons (two or more),
// all of `dim` values. One invocation per session; `b` and `s` are indices
// within the session's own network.

struct Params {
    dim: u32,
    sessions: u32,
    squared: u32,
    _pad: u32,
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
    for (var k = 0u; k < count; k++) {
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
    if (params.squared == 1u) {
        r.d_b = d_best;
        r.d_s = d_second;
    } else {
        r.d_b = sqrt(d_best);
        r.d_s = sqrt(d_second);
    }
    results[i] = r;
}
