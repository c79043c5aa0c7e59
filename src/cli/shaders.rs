//! `texmap shaders`: compile and reflect every shader, no device needed.

use anyhow::Result;

use super::{CliCtx, Outcome};
use crate::shader::{self, Reflection};

/// Arguments of `texmap shaders`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Prints one shader's reflected interface.
pub fn print_reflection(name: &str, r: &Reflection) {
    let [x, y, z] = r.workgroup_size;
    println!(
        "{name}.comp: local_size {x}x{y}x{z}, push constants {} bytes",
        r.push_constant_size
    );
    for b in &r.bindings {
        println!(
            "    set {} binding {} {:<14} {:?}",
            b.set,
            b.binding,
            b.name.as_deref().unwrap_or("?"),
            b.kind
        );
    }
    if let Some(v) = &r.naga_validation {
        println!("    naga validator (informational): {v}");
    }
}

/// Runs `texmap shaders`.
pub fn run(_args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let set = ctx.shader_set();
    let mut failed = 0;
    for name in set.compute_shaders()? {
        match shader::compile(&set, &name, &[]) {
            Ok(c) => print_reflection(&name, &c.reflection),
            Err(e) => {
                eprintln!("{e}");
                failed += 1;
            }
        }
    }
    Ok(if failed == 0 {
        Outcome::Success
    } else {
        eprintln!("{failed} shader(s) failed");
        Outcome::Failure
    })
}
