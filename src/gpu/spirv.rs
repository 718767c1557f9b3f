//! The kernel as SPIR-V whose every floating-point operation is exact.
//!
//! WGSL has no way to forbid a compiler from rewriting float arithmetic,
//! and SPIR-V allows it unless an operation carries the `NoContraction`
//! decoration. Drivers use that freedom: Mesa (lavapipe, and the hardware
//! drivers built on the same NIR compiler) applies its inexact algebraic
//! rules to undecorated operations — it turns `(1 + x) - 1` into `x`,
//! which cancels `ln_1p_f32`'s correction term, and regroups `(q + r) + 1`
//! in `exp_f32` — and hardware compilers fuse `a * b + c` into one
//! rounding. Each such rewrite moves the result by an ULP or more away
//! from the CPU's, which evaluates every operation as written.
//!
//! So on Vulkan the shader is not handed to wgpu as WGSL. naga (wgpu's
//! own shader translator) turns the WGSL into SPIR-V, [`exact`] decorates
//! the result of every float arithmetic instruction (`OpFNegate`,
//! `OpFAdd`, `OpFSub`, `OpFMul`, `OpFDiv`, `OpFRem`, `OpFMod`,
//! `OpVectorTimesScalar`, the matrix products and `OpDot`) with
//! `NoContraction`, and the words go to the driver as they are (wgpu's
//! passthrough shaders). A driver then may neither fuse nor regroup them:
//! each operation is one IEEE-754 rounding, as on the CPU.

/// The SPIR-V opcodes whose results [`exact`] decorates.
const FLOAT_ARITHMETIC: [u16; 14] = [
    127, // OpFNegate
    129, // OpFAdd
    131, // OpFSub
    133, // OpFMul
    136, // OpFDiv
    140, // OpFRem
    141, // OpFMod
    142, // OpVectorTimesScalar
    143, // OpMatrixTimesScalar
    144, // OpVectorTimesMatrix
    145, // OpMatrixTimesVector
    146, // OpMatrixTimesMatrix
    147, // OpOuterProduct
    148, // OpDot
];

/// Opcodes of the module sections before and including the annotations
/// (capabilities, extensions, imports, memory model, entry points,
/// execution modes, debug names and strings, decorations): the new
/// decorations go right after them, where the types begin.
const BEFORE_TYPES: [u16; 24] = [
    17, 10, 11, 14, 15, 16, 331, // capability … execution mode id
    7, 2, 3, 4, 5, 6, 330, 8,
    317, // debug: string, source…, name, member name, processed, line
    71, 72, 73, 74, 75, 332, 5632, 5633, // decorations
];

/// `OpDecorate` and the `NoContraction` decoration.
const OP_DECORATE: u32 = 71;
const NO_CONTRACTION: u32 = 42;

/// Compiles `source`'s compute entry point `entry` to SPIR-V 1.3 with every
/// float arithmetic result decorated `NoContraction` ([`exact`]).
pub(crate) fn compile(source: &str, entry: &str) -> Result<Vec<u32>, String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| format!("the shader did not parse: {}", e.emit_to_string(source)))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| format!("the shader did not validate: {}", e.emit_to_string(source)))?;
    let restrict = naga::proc::BoundsCheckPolicy::Restrict;
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        flags: naga::back::spv::WriterFlags::empty(),
        // every binding keeps its own @group/@binding numbers
        fake_missing_bindings: true,
        bounds_check_policies: naga::proc::BoundsCheckPolicies {
            index: restrict,
            buffer: restrict,
            image_load: restrict,
            binding_array: naga::proc::BoundsCheckPolicy::Unchecked,
        },
        ..Default::default()
    };
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: naga::ShaderStage::Compute,
        entry_point: entry.to_string(),
    };
    let words = naga::back::spv::write_vec(&module, &info, &options, Some(&pipeline))
        .map_err(|e| format!("the shader did not translate to SPIR-V: {e}"))?;
    exact(&words)
}

/// `words` with an `OpDecorate <id> NoContraction` for the result of every
/// float arithmetic instruction ([`FLOAT_ARITHMETIC`]) that does not carry
/// one yet, inserted at the end of the annotation section. `Err` when the
/// words are not a well-formed SPIR-V module.
pub(crate) fn exact(words: &[u32]) -> Result<Vec<u32>, String> {
    const HEADER: usize = 5;
    if words.len() < HEADER || words[0] != 0x0723_0203 {
        return Err("not a SPIR-V module (magic number)".into());
    }
    let mut at = HEADER;
    let mut types_at = None;
    let mut decorated = std::collections::BTreeSet::new();
    let mut results = Vec::new();
    while at < words.len() {
        let count = (words[at] >> 16) as usize;
        let op = (words[at] & 0xffff) as u16;
        if count == 0 || at + count > words.len() {
            return Err(format!("malformed SPIR-V instruction at word {at}"));
        }
        if types_at.is_none() && !BEFORE_TYPES.contains(&op) {
            types_at = Some(at);
        }
        if op as u32 == OP_DECORATE && count >= 3 && words[at + 2] == NO_CONTRACTION {
            decorated.insert(words[at + 1]);
        }
        if FLOAT_ARITHMETIC.contains(&op) && count >= 3 {
            results.push(words[at + 2]);
        }
        at += count;
    }
    let types_at = types_at.unwrap_or(words.len());
    let mut out = Vec::with_capacity(words.len() + 3 * results.len());
    out.extend_from_slice(&words[..types_at]);
    for id in results.into_iter().filter(|id| !decorated.contains(id)) {
        out.extend([(3 << 16) | OP_DECORATE, id, NO_CONTRACTION]);
    }
    out.extend_from_slice(&words[types_at..]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Words of the instructions of `m` (after the header) with opcode `op`.
    fn instructions(m: &[u32], op: u32) -> Vec<Vec<u32>> {
        let mut at = 5;
        let mut v = Vec::new();
        while at < m.len() {
            let n = (m[at] >> 16) as usize;
            if m[at] & 0xffff == op {
                v.push(m[at..at + n].to_vec());
            }
            at += n;
        }
        v
    }

    #[test]
    fn every_float_operation_is_decorated_once_before_the_types() {
        let src = "@group(0) @binding(0) var<storage, read_write> b: array<f32>;\n\
                   @compute @workgroup_size(1) fn main() {\n\
                   let x = b[0]; let u = 1.0 + x;\n\
                   b[1] = (x - (u - 1.0)) / u * -x + dot(vec2(x, u), vec2(u, x));\n}";
        let m = compile(src, "main").unwrap();
        let decorations: Vec<u32> = instructions(&m, OP_DECORATE)
            .into_iter()
            .filter(|d| d[2] == NO_CONTRACTION)
            .map(|d| d[1])
            .collect();
        let mut ops = Vec::new();
        for op in FLOAT_ARITHMETIC {
            ops.extend(instructions(&m, op as u32).into_iter().map(|i| i[2]));
        }
        // adds, subs, mul, div, negate and the dot at least
        assert!(ops.len() >= 6, "{ops:?}");
        let mut sorted = decorations.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), decorations.len(), "a result decorated twice");
        for id in &ops {
            assert!(decorations.contains(id), "%{id} not NoContraction");
        }
        // the decorations precede the first type declaration (OpTypeVoid 19
        // or any other: the first opcode outside the preamble)
        let mut at = 5;
        let mut seen_type = false;
        while at < m.len() {
            let op = (m[at] & 0xffff) as u16;
            if !BEFORE_TYPES.contains(&op) {
                seen_type = true;
            } else if seen_type && op as u32 == OP_DECORATE {
                panic!("a decoration after the types");
            }
            at += (m[at] >> 16) as usize;
        }
        // decorating twice changes nothing
        assert_eq!(exact(&m).unwrap(), m);
    }

    #[test]
    fn malformed_modules_are_refused() {
        assert!(exact(&[1, 2, 3]).is_err());
        assert!(exact(&[0x0723_0203, 0x10000, 0, 10, 0, (9 << 16) | 17]).is_err());
        assert!(exact(&[0x0723_0203, 0x10000, 0, 10, 0, 0]).is_err());
    }
}
