//! A minimal MATLAB level-5 writer for tests: uncompressed numeric arrays, written from the
//! format's documentation ("MAT-File Format", MathWorks, 2019: a 128-byte header, then one
//! miMATRIX element per array holding flags, dimensions, name and real part, each padded to
//! 8 bytes). It lets a test build `meta.mat` files with a field missing or a quirky shape.

/// One array to write: name, dimensions, values in column-major order, stored as `class`.
pub struct Var<'a> {
    pub name: &'a str,
    pub dims: &'a [i32],
    pub values: &'a [f64],
    pub class: Class,
}

#[derive(Clone, Copy)]
pub enum Class {
    /// mxDOUBLE_CLASS with miDOUBLE data.
    Double,
    /// mxSINGLE_CLASS with miSINGLE data (the synthetic frames' poses).
    Single,
    /// mxDOUBLE_CLASS stored as miUINT8, as MATLAB compacts whole numbers.
    DoubleAsUint8,
}

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MX_DOUBLE_CLASS: u32 = 6;
const MX_SINGLE_CLASS: u32 = 7;

fn element(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    while !out.len().is_multiple_of(8) {
        out.push(0);
    }
}

/// The bytes of a `.mat` file holding `vars`.
pub fn mat_bytes(vars: &[Var]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut text = b"MATLAB 5.0 MAT-file, written by the scenes tests".to_vec();
    text.resize(116, b' ');
    out.extend_from_slice(&text);
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    for v in vars {
        let class = match v.class {
            Class::Double | Class::DoubleAsUint8 => MX_DOUBLE_CLASS,
            Class::Single => MX_SINGLE_CLASS,
        };
        let mut body = Vec::new();
        let flags: Vec<u8> = [class, 0u32].iter().flat_map(|x| x.to_le_bytes()).collect();
        element(&mut body, MI_UINT32, &flags);
        let dims: Vec<u8> = v.dims.iter().flat_map(|d| d.to_le_bytes()).collect();
        element(&mut body, MI_INT32, &dims);
        element(&mut body, MI_INT8, v.name.as_bytes());
        let (ty, data): (u32, Vec<u8>) = match v.class {
            Class::Double => (
                MI_DOUBLE,
                v.values.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            Class::Single => (
                MI_SINGLE,
                v.values
                    .iter()
                    .flat_map(|&x| (x as f32).to_le_bytes())
                    .collect(),
            ),
            Class::DoubleAsUint8 => (MI_UINT8, v.values.iter().map(|&x| x as u8).collect()),
        };
        element(&mut body, ty, &data);
        element(&mut out, MI_MATRIX, &body);
    }
    out
}
