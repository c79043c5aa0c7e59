mod common;
use texmap::gpu::ops::sample2d::*;
use texmap::params::sample2d::GridTransform;
use texmap::params::sampler::*;
use texmap::texture::*;
#[test]
fn scratch_bench() {
    let gpu = common::gpu();
    let tex = Texture2D::random(2048, 2048, Format::Rgba8, 1).unwrap();
    let gt = upload(gpu, &tex, true).unwrap();
    let p = SamplerParams::new(Filter::Linear, [Wrap::Repeat; 3], Convention::Center, Origin::UpperLeft);
    let coords = Coords::Grid { width: 4096, height: 4096, transform: GridTransform::default().to_params(4096, 4096, false) };
    let vs = std::env::var("VARIANTS").unwrap();
    let variants: Vec<(&str, Vec<(&str, &str)>)> = vs.split(';').map(|v| {
        let defs: Vec<(&str,&str)> = v.split(',').filter(|d| !d.is_empty()).map(|d| (d, "1")).collect();
        (v, defs)
    }).collect();
    let mut preps = Vec::new();
    for (name, defs) in &variants {
        EXTRA.with(|e| *e.borrow_mut() = defs.iter().map(|(a,b)| (a.to_string(), b.to_string())).collect());
        let be = if name.contains("DRIVER") { Backend::Driver } else { Backend::Glsl };
        preps.push((name, prepare(gpu, &gt, &p, &coords, be, Output::Unorm8).unwrap()));
    }
    let mut best = vec![0f64; preps.len()];
    for _ in 0..8 {
        for (k, (_, pr)) in preps.iter().enumerate() {
            let ns = pr.run(gpu).unwrap();
            best[k] = best[k].max(16777216.0 / ns * 1e3);
        }
    }
    for (k, (n, _)) in preps.iter().enumerate() { println!("{:40} {:.1} Msamp/s", n, best[k]); }
}
