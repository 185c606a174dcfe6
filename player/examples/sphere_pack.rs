//! Writes a small animated test pack (a deforming sphere, clips "pulse" and "wave"):
//! `cargo run -p surfpack-player --example sphere_pack -- OUT.pack`.

fn main() {
    let Some(out) = std::env::args().nth(1) else {
        eprintln!("usage: sphere_pack OUT.pack");
        std::process::exit(2);
    };
    let mesh = surfpack_player::shapes::uv_sphere(0.6, 24, 48);
    let bytes = surfpack_player::shapes::animated_pack("sphere", &mesh, 30);
    if let Err(e) = surfpack_formats::write::write_atomic(std::path::Path::new(&out), &bytes) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
    println!("wrote {out} ({} bytes)", bytes.len());
}
