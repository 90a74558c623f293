//! libm.zig: the math functions a double build may call that zig's compiler_rt lacks.
//!
//! compiler_rt (linked into every build) already has sin, cos, sqrt, fabs, fmin, fmax,
//! exp, log, floor, ... ; these complete the set the generated C uses. Linked only when a
//! build is made with allow_libm: single-precision firmware links no math library.
//! zig's std.math implementations are ports of musl's.
const std = @import("std");

export fn atan2(y: f64, x: f64) f64 {
    return std.math.atan2(y, x);
}

export fn atan2f(y: f32, x: f32) f32 {
    return std.math.atan2(y, x);
}

export fn tanh(x: f64) f64 {
    return std.math.tanh(x);
}

export fn tanhf(x: f32) f32 {
    return std.math.tanh(x);
}
