//! A player frame (tick, sample, normals, raster incl. ground, shadow and wireframe)
//! allocates nothing once the app and image exist: a counting global allocator watches.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use surfpack_player::app::App;
use surfpack_player::input::{Input, Key};
use surfpack_player::raster::Rasterizer;
use surfpack_player::shapes;
use surfpack_runtime::Pack;

struct Counting;
thread_local! {
    // Per thread: the test harness allocates on other threads at any time.
    static WATCHED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if WATCHED.with(|w| w.get()) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn rendering_frames_allocates_nothing() {
    let bytes = surfpack_formats::write::aligned_copy(&shapes::animated_pack("a", &shapes::uv_sphere(0.6, 16, 32), 24));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut app = App::new(pack).unwrap();
    app.apply(&Input::Key(Key::W));
    let mut image = Rasterizer::new(200, 150);
    app.render(&mut image);
    WATCHED.with(|w| w.set(true));
    for _ in 0..300 {
        app.tick(1.0 / 30.0);
        app.apply(&Input::Orbit { yaw: 2.0, pitch: 0.1 });
        app.render(&mut image);
    }
    WATCHED.with(|w| w.set(false));
    let allocations = COUNT.with(|c| c.get());
    assert_eq!(allocations, 0, "{allocations} allocations in 300 frames");
    assert!(image.count_pixels_not(0) > 0);
}
