//! What the fuzz targets share: an allocation counter (the controller tick
//! must not allocate) and robots drawn from a plausible range.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use arbitrary::Arbitrary;
use twmr_core::RobotParams;

/// The system allocator, counting the allocations of the current thread
/// while [`count_allocations`] runs a closure.
pub struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the allocator may run while thread-locals are torn down.
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to `System`; the counter only
// touches const-initialized thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Run `f`, returning its result and the number of heap allocations it made
/// on this thread.
pub fn count_allocations<T>(f: impl FnOnce() -> T) -> (T, u64) {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|on| on.set(true));
    let out = f();
    COUNTING.with(|on| on.set(false));
    (out, COUNT.with(|c| c.get()))
}

/// A factor in `[0.5, 2]` from a byte (`128` is about 1).
pub fn factor(b: u8) -> f64 {
    0.5 + 1.5 * f64::from(b) / 255.0
}

/// A robot in a plausible range: the reference robot with its main
/// dimensions, masses and motor limits each scaled by a factor in
/// `[0.5, 2]`, and a load of 0 to 10 kg.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub struct RobotSpec {
    pub scale: [u8; 10],
    pub load: u8,
}

impl RobotSpec {
    /// The robot (not validated: a combination may still be refused by the
    /// constructors, which is then the expected outcome).
    pub fn params(&self) -> RobotParams {
        let d = RobotParams::default();
        let s = self.scale.map(factor);
        RobotParams {
            wheel_radius: d.wheel_radius * s[0],
            tread: d.tread * s[1],
            body_mass: d.body_mass * s[2],
            body_com_height: d.body_com_height * s[3],
            arm_joint_height: d.arm_joint_height * s[4],
            arm_mass: d.arm_mass * s[5],
            load_distance: d.load_distance * s[6],
            wheel_gear_ratio: d.wheel_gear_ratio * s[7],
            wheel_torque_limit: d.wheel_torque_limit * s[8],
            arm_torque_limit: d.arm_torque_limit * s[9],
            load_mass: 10.0 * f64::from(self.load) / 255.0,
            ..d
        }
    }
}
