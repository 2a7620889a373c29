use telesync_sim::font::HersheyFont;
use telesync_sim::operator::layout;
fn main() {
    let font = HersheyFont::script_simplex();
    println!("x-height units {}", font.x_height());
    let p = layout(&font, "meca", 0.045, Some(0.16), [0.0, 0.0]).unwrap();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for q in &p.points { x0 = x0.min(q[0]); x1 = x1.max(q[0]); y0 = y0.min(q[1]); y1 = y1.max(q[1]); }
    println!("x [{x0:.4}, {x1:.4}] y [{y0:.4}, {y1:.4}] length {:.3} m, {} points", p.length(), p.points.len());
}
