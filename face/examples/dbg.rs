use facecast_face::*;
fn main() {
    let h = Head::male();
    let p = h.positions();
    for v in 0..h.surfaces()[0].vertices.end as usize {
        let q = p[v];
        if q.x.abs() < 0.01 && q.z > 30.0 {
            println!("{v} p={:.1?} {:?}", q.to_array(), h.vertex_materials()[v]);
        }
    }
}
