// Visibility pass: which triangle each texel of a perspective view sees.
//
// The view looks along its z axis; a world point p maps to view coordinates
// q = R (p - origin) and to the tangent plane (x / z, y / z), which the
// off-centre projection stretches over the target. Depth is reversed
// (near / z: 1 at the near plane, 0 at infinity, compare "greater") for
// precision far out. The target holds the triangle id + 1 (0 = nothing).

struct View {
    // rows of R: the view's x, y, z axes in the world frame
    axis_x: vec4<f32>,
    axis_y: vec4<f32>,
    axis_z: vec4<f32>,
    origin: vec4<f32>,
    // clip.x = sx * x + ox * z, clip.y = sy * y + oy * z
    proj: vec4<f32>,
    // x: near plane (m)
    near: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;

struct VOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(flat) id: u32,
};

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) id: u32) -> VOut {
    let q = p - view.origin.xyz;
    let x = dot(view.axis_x.xyz, q);
    let y = dot(view.axis_y.xyz, q);
    let z = dot(view.axis_z.xyz, q);
    var o: VOut;
    o.pos = vec4<f32>(view.proj.x * x + view.proj.y * z, view.proj.z * y + view.proj.w * z, view.near.x, z);
    o.id = id;
    return o;
}

@fragment
fn fs(i: VOut) -> @location(0) u32 {
    return i.id;
}
