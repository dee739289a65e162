// The procedural surface texture of shading.rs (`texture`), for compute
// shaders: two octaves of trilinearly interpolated value noise on 0.25 m and
// 1 m lattices, the lattice values from a 32-bit multiply-xorshift hash of
// the cell's coordinates. Same operations in the same order as the CPU
// version, so the two agree to float rounding (tests measure it).

// a value in [-1, 1) from a lattice point's mixed coordinates
fn lattice_value(mixed: u32) -> f32 {
    var h = mixed;
    h ^= h >> 15u;
    h = h * 0x2C1B3C6Du;
    h ^= h >> 12u;
    h = h * 0x297A2D39u;
    h ^= h >> 15u;
    return f32(h >> 8u) / 8388608.0 - 1.0;
}

fn corner(cell: vec3<i32>, d: vec3<i32>) -> f32 {
    let q = bitcast<vec3<u32>>(cell + d);
    return lattice_value((q.x * 0x8DA6B343u) ^ (q.y * 0xD8163841u) ^ (q.z * 0xCB1AB31Fu));
}

// trilinear interpolation as the CPU does it: lerps along x, then y, then z
fn value_noise(p: vec3<f32>) -> f32 {
    let c = floor(p);
    let t = p - c;
    let s = t * t * (vec3(3.0) - 2.0 * t);
    let cell = vec3<i32>(c);
    // lanes (dy, dz) = 00, 01, 10, 11
    let lo = vec4(corner(cell, vec3(0, 0, 0)), corner(cell, vec3(0, 0, 1)), corner(cell, vec3(0, 1, 0)), corner(cell, vec3(0, 1, 1)));
    let hi = vec4(corner(cell, vec3(1, 0, 0)), corner(cell, vec3(1, 0, 1)), corner(cell, vec3(1, 1, 0)), corner(cell, vec3(1, 1, 1)));
    let x = lo + (hi - lo) * s.x;
    let z0 = x.x + (x.z - x.x) * s.y;
    let z1 = x.y + (x.w - x.y) * s.y;
    return z0 + (z1 - z0) * s.z;
}

// in [-1, 1], for a world point (m)
fn surface_texture(p: vec3<f32>) -> f32 {
    return 0.6 * value_noise(p * 4.0) + 0.4 * value_noise(p);
}

@group(0) @binding(0) var<storage, read> points_m: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> values: array<f32>;

// invocation i: the texture at points_m[i].xyz
@compute @workgroup_size(64)
fn texture_points(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = id.x + id.y * groups.x * 64u;
    if i >= arrayLength(&points_m) {
        return;
    }
    values[i] = surface_texture(points_m[i].xyz);
}
