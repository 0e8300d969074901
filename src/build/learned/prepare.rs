//! Model preparation: rewrites a MediaPipe TFLite flatbuffer into operators the published
//! `tract-tflite` runs (issue 9).
//!
//! The file is read through tract-tflite's public schema types into a small in-memory graph
//! ([`Graph`]), rewritten, and written back with `flatbuffers`. Rewrites:
//! - `DEQUANTIZE` of a constant f16 tensor → the f32 constant itself (the op disappears);
//! - MediaPipe's custom `Convolution2DTransposeBias` (kernel 2×2, stride 2, SAME: output
//!   windows never overlap) → a 1×1 `CONV_2D` to `4·C_out` channels with the bias repeated,
//!   then `RESHAPE [1,H,W,2,2,C]`, `TRANSPOSE [0,1,3,2,4,5]`, `RESHAPE [1,2H,2W,C]`
//!   (a depth-to-space; tract-tflite has no `TRANSPOSE_CONV`);
//! - `MEAN` over the spatial axes with `keep_dims` → `AVERAGE_POOL_2D` over the whole plane.
//!
//! Every other operator is copied with its options; an options table this pass does not know is
//! an error naming the operator, never a silent drop.

use tract_tflite::tflite::{self, ActivationFunctionType, BuiltinOperator, BuiltinOptions, Padding, TensorType};

/// Why a model could not be prepared (the caller adds the file name).
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error("not a TFLite flatbuffer: {0}")]
    Flatbuffer(String),
    #[error("{0}")]
    Unsupported(String),
}

fn unsupported(msg: impl Into<String>) -> PrepareError {
    PrepareError::Unsupported(msg.into())
}

#[derive(Clone, Debug)]
struct OpCode {
    code: i32,
    custom: Option<String>,
    version: i32,
}

#[derive(Clone, Debug)]
struct TensorDef {
    name: String,
    shape: Vec<i32>,
    dtype: TensorType,
    data: Option<Vec<u8>>,
}

/// Options of the operators these models use, as plain values (the generated `*Args` structs
/// are not `Clone`).
#[derive(Clone, Debug)]
enum Opts {
    None,
    Conv {
        padding: Padding,
        stride: (i32, i32),
        act: ActivationFunctionType,
        dilation: (i32, i32),
    },
    Depthwise {
        padding: Padding,
        stride: (i32, i32),
        multiplier: i32,
        act: ActivationFunctionType,
        dilation: (i32, i32),
    },
    Pool {
        padding: Padding,
        stride: (i32, i32),
        filter: (i32, i32),
        act: ActivationFunctionType,
    },
    Add {
        act: ActivationFunctionType,
    },
    Mul {
        act: ActivationFunctionType,
    },
    Sub {
        act: ActivationFunctionType,
    },
    Concat {
        axis: i32,
        act: ActivationFunctionType,
    },
    Resize {
        align_corners: bool,
        half_pixel: bool,
    },
    Reshape {
        new_shape: Option<Vec<i32>>,
    },
    Reducer {
        keep_dims: bool,
    },
    /// A table without fields (PadOptions, TransposeOptions, …): rewritten empty with its type.
    Empty(BuiltinOptions),
}

#[derive(Clone, Debug)]
struct Node {
    opcode: usize,
    inputs: Vec<i32>,
    outputs: Vec<i32>,
    opts: Opts,
    custom_options: Option<Vec<u8>>,
}

/// A TFLite subgraph held in memory while it is rewritten.
#[derive(Clone, Debug)]
pub struct Graph {
    version: u32,
    opcodes: Vec<OpCode>,
    tensors: Vec<TensorDef>,
    nodes: Vec<Node>,
    inputs: Vec<i32>,
    outputs: Vec<i32>,
}

/// What [`prepare`] changed, for reports and tests.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PrepareStats {
    pub dequantize_folded: usize,
    pub transpose_convs_rewritten: usize,
    pub means_rewritten: usize,
}

/// Reads, rewrites and re-serialises a TFLite model.
pub fn prepare(bytes: &[u8]) -> Result<(Vec<u8>, PrepareStats), PrepareError> {
    let mut g = Graph::read(bytes)?;
    let stats = g.rewrite()?;
    Ok((g.write(), stats))
}

fn opts_of(op: &tflite::Operator) -> Result<Opts, PrepareError> {
    let t = op.builtin_options_type();
    let missing = || unsupported(format!("options table {t:?} announced but absent"));
    Ok(match t {
        BuiltinOptions::NONE => Opts::None,
        BuiltinOptions::Conv2DOptions => {
            let o = op.builtin_options_as_conv_2_doptions().ok_or_else(missing)?;
            Opts::Conv { padding: o.padding(), stride: (o.stride_w(), o.stride_h()), act: o.fused_activation_function(), dilation: (o.dilation_w_factor(), o.dilation_h_factor()) }
        }
        BuiltinOptions::DepthwiseConv2DOptions => {
            let o = op.builtin_options_as_depthwise_conv_2_doptions().ok_or_else(missing)?;
            Opts::Depthwise {
                padding: o.padding(),
                stride: (o.stride_w(), o.stride_h()),
                multiplier: o.depth_multiplier(),
                act: o.fused_activation_function(),
                dilation: (o.dilation_w_factor(), o.dilation_h_factor()),
            }
        }
        BuiltinOptions::Pool2DOptions => {
            let o = op.builtin_options_as_pool_2_doptions().ok_or_else(missing)?;
            Opts::Pool { padding: o.padding(), stride: (o.stride_w(), o.stride_h()), filter: (o.filter_width(), o.filter_height()), act: o.fused_activation_function() }
        }
        BuiltinOptions::AddOptions => {
            let o = op.builtin_options_as_add_options().ok_or_else(missing)?;
            Opts::Add { act: o.fused_activation_function() }
        }
        BuiltinOptions::MulOptions => {
            let o = op.builtin_options_as_mul_options().ok_or_else(missing)?;
            Opts::Mul { act: o.fused_activation_function() }
        }
        BuiltinOptions::SubOptions => {
            let o = op.builtin_options_as_sub_options().ok_or_else(missing)?;
            Opts::Sub { act: o.fused_activation_function() }
        }
        BuiltinOptions::ConcatenationOptions => {
            let o = op.builtin_options_as_concatenation_options().ok_or_else(missing)?;
            Opts::Concat { axis: o.axis(), act: o.fused_activation_function() }
        }
        BuiltinOptions::ResizeBilinearOptions => {
            let o = op.builtin_options_as_resize_bilinear_options().ok_or_else(missing)?;
            Opts::Resize { align_corners: o.align_corners(), half_pixel: o.half_pixel_centers() }
        }
        BuiltinOptions::ReshapeOptions => {
            let o = op.builtin_options_as_reshape_options().ok_or_else(missing)?;
            Opts::Reshape { new_shape: o.new_shape().map(|v| v.iter().collect()) }
        }
        BuiltinOptions::ReducerOptions => {
            let o = op.builtin_options_as_reducer_options().ok_or_else(missing)?;
            Opts::Reducer { keep_dims: o.keep_dims() }
        }
        BuiltinOptions::PadOptions | BuiltinOptions::PadV2Options | BuiltinOptions::TransposeOptions | BuiltinOptions::HardSwishOptions | BuiltinOptions::DequantizeOptions => Opts::Empty(t),
        other => return Err(unsupported(format!("operator options {other:?} are not handled"))),
    })
}

impl Graph {
    /// Parses the flatbuffer's first subgraph.
    pub fn read(bytes: &[u8]) -> Result<Graph, PrepareError> {
        let model = tflite::root_as_model(bytes).map_err(|e| PrepareError::Flatbuffer(e.to_string()))?;
        let fb = |what: &str| PrepareError::Flatbuffer(format!("no {what}"));
        let opcodes = model
            .operator_codes()
            .ok_or_else(|| fb("operator codes"))?
            .iter()
            .map(|c| OpCode { code: (c.deprecated_builtin_code() as i32).max(c.builtin_code().0), custom: c.custom_code().map(str::to_owned), version: c.version() })
            .collect();
        let buffers = model.buffers().ok_or_else(|| fb("buffers"))?;
        let subgraphs = model.subgraphs().ok_or_else(|| fb("subgraphs"))?;
        if subgraphs.len() != 1 {
            return Err(unsupported(format!("{} subgraphs (one expected)", subgraphs.len())));
        }
        let sg = subgraphs.get(0);
        let mut tensors = vec![];
        for (i, t) in sg.tensors().ok_or_else(|| fb("tensors"))?.iter().enumerate() {
            if t.sparsity().is_some() {
                return Err(unsupported(format!("tensor {i} is sparse (DENSIFY)")));
            }
            if let Some(q) = t.quantization() {
                if q.scale().is_some_and(|s| !s.is_empty()) {
                    return Err(unsupported(format!("tensor {i} is quantized")));
                }
            }
            let data = match t.buffer() {
                0 => None,
                b => buffers.get(b as usize).data().map(|d| d.bytes().to_vec()).filter(|d| !d.is_empty()),
            };
            tensors.push(TensorDef {
                name: t.name().map(str::to_owned).unwrap_or_else(|| format!("tensor_{i}")),
                shape: t.shape().map(|s| s.iter().collect()).unwrap_or_default(),
                dtype: t.type_(),
                data,
            });
        }
        let mut nodes = vec![];
        for op in sg.operators().ok_or_else(|| fb("operators"))?.iter() {
            nodes.push(Node {
                opcode: op.opcode_index() as usize,
                inputs: op.inputs().map(|v| v.iter().collect()).unwrap_or_default(),
                outputs: op.outputs().map(|v| v.iter().collect()).unwrap_or_default(),
                opts: opts_of(&op)?,
                custom_options: op.custom_options().map(|v| v.bytes().to_vec()),
            });
        }
        Ok(Graph {
            version: model.version(),
            opcodes,
            tensors,
            nodes,
            inputs: sg.inputs().map(|v| v.iter().collect()).unwrap_or_default(),
            outputs: sg.outputs().map(|v| v.iter().collect()).unwrap_or_default(),
        })
    }

    fn op_name(&self, n: &Node) -> String {
        let c = &self.opcodes[n.opcode];
        match &c.custom {
            Some(name) if c.code == BuiltinOperator::CUSTOM.0 => name.clone(),
            _ => format!("{:?}", BuiltinOperator(c.code)),
        }
    }

    /// Operator names in graph order (custom ops by their custom code).
    pub fn op_names(&self) -> Vec<String> {
        self.nodes.iter().map(|n| self.op_name(n)).collect()
    }

    fn opcode(&mut self, code: BuiltinOperator) -> usize {
        if let Some(i) = self.opcodes.iter().position(|c| c.code == code.0 && c.custom.is_none()) {
            return i;
        }
        self.opcodes.push(OpCode { code: code.0, custom: None, version: 1 });
        self.opcodes.len() - 1
    }

    fn add_tensor(&mut self, name: String, shape: Vec<i32>, dtype: TensorType, data: Option<Vec<u8>>) -> i32 {
        self.tensors.push(TensorDef { name, shape, dtype, data });
        self.tensors.len() as i32 - 1
    }

    fn const_f32(&self, t: i32) -> Result<Vec<f32>, PrepareError> {
        let def = &self.tensors[t as usize];
        match (&def.data, def.dtype) {
            (Some(d), TensorType::FLOAT32) => Ok(d.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()),
            _ => Err(unsupported(format!("tensor {} ({}) is not a constant f32", t, def.name))),
        }
    }

    fn shape(&self, t: i32) -> &[i32] {
        &self.tensors[t as usize].shape
    }

    /// Runs every rewrite; the graph then holds only operators tract-tflite runs.
    pub fn rewrite(&mut self) -> Result<PrepareStats, PrepareError> {
        let mut stats = PrepareStats::default();
        let nodes = std::mem::take(&mut self.nodes);
        let mut out = Vec::with_capacity(nodes.len());
        for n in nodes {
            let name = self.op_name(&n);
            match name.as_str() {
                "DEQUANTIZE" => {
                    self.fold_dequantize(&n)?;
                    stats.dequantize_folded += 1;
                }
                "Convolution2DTransposeBias" => {
                    out.extend(self.transpose_conv(&n)?);
                    stats.transpose_convs_rewritten += 1;
                }
                "MEAN" => {
                    out.push(self.mean_to_pool(&n)?);
                    stats.means_rewritten += 1;
                }
                _ if self.opcodes[n.opcode].code == BuiltinOperator::CUSTOM.0 => {
                    return Err(unsupported(format!("custom operator {name}")));
                }
                _ => out.push(n),
            }
        }
        self.nodes = out;
        // Constants no operator reads any more (the f16 originals) are dropped from the output.
        let mut used = vec![false; self.tensors.len()];
        for n in &self.nodes {
            for &t in n.inputs.iter().chain(&n.outputs) {
                if t >= 0 {
                    used[t as usize] = true;
                }
            }
        }
        for (t, u) in self.tensors.iter_mut().zip(used) {
            if !u {
                t.data = None;
            }
        }
        Ok(stats)
    }

    fn fold_dequantize(&mut self, n: &Node) -> Result<(), PrepareError> {
        let (&src, &dst) = (n.inputs.first().unwrap_or(&-1), n.outputs.first().unwrap_or(&-1));
        if src < 0 || dst < 0 {
            return Err(unsupported("DEQUANTIZE without input or output"));
        }
        let s = &self.tensors[src as usize];
        let data = match (&s.data, s.dtype) {
            (Some(d), TensorType::FLOAT16) => d.chunks_exact(2).flat_map(|b| f16_to_f32(u16::from_le_bytes([b[0], b[1]])).to_le_bytes()).collect::<Vec<u8>>(),
            _ => return Err(unsupported(format!("DEQUANTIZE of {} (only constant f16 is handled)", s.name))),
        };
        let d = &mut self.tensors[dst as usize];
        d.dtype = TensorType::FLOAT32;
        d.data = Some(data);
        Ok(())
    }

    /// `Convolution2DTransposeBias` (inputs: x [1,H,W,Ci], w [Co,2,2,Ci], b [Co]) as a 1×1
    /// convolution followed by a depth-to-space built from RESHAPE and TRANSPOSE.
    fn transpose_conv(&mut self, n: &Node) -> Result<Vec<Node>, PrepareError> {
        let [x, w, b] = n.inputs[..] else {
            return Err(unsupported("Convolution2DTransposeBias without 3 inputs"));
        };
        let y = n.outputs[0];
        let ws = self.shape(w).to_vec();
        let xs = self.shape(x).to_vec();
        if ws.len() != 4 || ws[1] != 2 || ws[2] != 2 || xs.len() != 4 || xs[0] != 1 {
            return Err(unsupported(format!("Convolution2DTransposeBias weights {ws:?} input {xs:?} (2×2 kernel expected)")));
        }
        if let Some(o) = &n.custom_options {
            // TfLiteTransposeConvParams { padding, stride_width, stride_height } as raw i32s.
            let p: Vec<i32> = o.chunks_exact(4).map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            if p.len() >= 3 && (p[1] != 2 || p[2] != 2) {
                return Err(unsupported(format!("Convolution2DTransposeBias strides {:?} (2 expected)", &p[1..3])));
            }
        }
        let (co, ci, h, wd) = (ws[0] as usize, ws[3] as usize, xs[1], xs[2]);
        let wv = self.const_f32(w)?;
        let bv = self.const_f32(b)?;
        if wv.len() != co * 4 * ci || bv.len() != co {
            return Err(unsupported("Convolution2DTransposeBias constant sizes"));
        }
        // New output channel k = (ky·2 + kx)·Co + o takes w[o, ky, kx, :].
        let mut w2 = Vec::with_capacity(wv.len() * 4);
        for kk in 0..4 {
            for o in 0..co {
                let base = (o * 4 + kk) * ci;
                w2.extend(wv[base..base + ci].iter().flat_map(|v| v.to_le_bytes()));
            }
        }
        let b2: Vec<u8> = (0..4).flat_map(|_| bv.iter().flat_map(|v| v.to_le_bytes())).collect();
        let base = self.tensors[y as usize].name.clone();
        let co4 = 4 * co as i32;
        let ct = self.add_tensor(format!("{base}/prep_w"), vec![co4, 1, 1, ci as i32], TensorType::FLOAT32, Some(w2));
        let cb = self.add_tensor(format!("{base}/prep_b"), vec![co4], TensorType::FLOAT32, Some(b2));
        let t1 = self.add_tensor(format!("{base}/prep_conv"), vec![1, h, wd, co4], TensorType::FLOAT32, None);
        let s6 = [1, h, wd, 2, 2, co as i32];
        let i32s = |v: &[i32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let sh6 = self.add_tensor(format!("{base}/prep_shape6"), vec![6], TensorType::INT32, Some(i32s(&s6)));
        let t2 = self.add_tensor(format!("{base}/prep_split"), s6.to_vec(), TensorType::FLOAT32, None);
        let perm = self.add_tensor(format!("{base}/prep_perm"), vec![6], TensorType::INT32, Some(i32s(&[0, 1, 3, 2, 4, 5])));
        let s6t = vec![1, h, 2, wd, 2, co as i32];
        let t3 = self.add_tensor(format!("{base}/prep_interleave"), s6t, TensorType::FLOAT32, None);
        let s4 = [1, 2 * h, 2 * wd, co as i32];
        let sh4 = self.add_tensor(format!("{base}/prep_shape4"), vec![4], TensorType::INT32, Some(i32s(&s4)));
        let conv = self.opcode(BuiltinOperator::CONV_2D);
        let reshape = self.opcode(BuiltinOperator::RESHAPE);
        let transpose = self.opcode(BuiltinOperator::TRANSPOSE);
        let node = |opcode, inputs: Vec<i32>, outputs: Vec<i32>, opts| Node { opcode, inputs, outputs, opts, custom_options: None };
        Ok(vec![
            node(conv, vec![x, ct, cb], vec![t1], Opts::Conv { padding: Padding::VALID, stride: (1, 1), act: ActivationFunctionType::NONE, dilation: (1, 1) }),
            node(reshape, vec![t1, sh6], vec![t2], Opts::Reshape { new_shape: None }),
            node(transpose, vec![t2, perm], vec![t3], Opts::Empty(BuiltinOptions::TransposeOptions)),
            node(reshape, vec![t3, sh4], vec![y], Opts::Reshape { new_shape: None }),
        ])
    }

    /// `MEAN` over axes {1, 2} of an NHWC tensor with `keep_dims` → a whole-plane average pool.
    fn mean_to_pool(&mut self, n: &Node) -> Result<Node, PrepareError> {
        let (x, axes) = (n.inputs[0], n.inputs[1]);
        let xs = self.shape(x).to_vec();
        let ax = self.tensors[axes as usize].data.clone().unwrap_or_default();
        let mut ax: Vec<i32> = ax.chunks_exact(4).map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        ax.sort_unstable();
        let keep = matches!(n.opts, Opts::Reducer { keep_dims: true });
        if xs.len() != 4 || ax != [1, 2] || !keep {
            return Err(unsupported(format!("MEAN over axes {ax:?} of {xs:?} keep_dims {keep} (only [1, 2] kept is handled)")));
        }
        Ok(Node {
            opcode: self.opcode(BuiltinOperator::AVERAGE_POOL_2D),
            inputs: vec![x],
            outputs: n.outputs.clone(),
            opts: Opts::Pool { padding: Padding::VALID, stride: (1, 1), filter: (xs[2], xs[1]), act: ActivationFunctionType::NONE },
            custom_options: None,
        })
    }

    /// Serialises the graph as a TFLite flatbuffer.
    pub fn write(&self) -> Vec<u8> {
        use flatbuffers::{FlatBufferBuilder, WIPOffset};
        let mut fb = FlatBufferBuilder::with_capacity(1 << 20);
        let mut buffers = vec![tflite::Buffer::create(&mut fb, &tflite::BufferArgs { data: None })];
        let mut tensors = vec![];
        for t in &self.tensors {
            let buffer = match &t.data {
                Some(d) => {
                    let data = fb.create_vector(d);
                    buffers.push(tflite::Buffer::create(&mut fb, &tflite::BufferArgs { data: Some(data) }));
                    buffers.len() as u32 - 1
                }
                None => 0,
            };
            let args = tflite::TensorArgs { shape: Some(fb.create_vector(&t.shape)), type_: t.dtype, buffer, name: Some(fb.create_string(&t.name)), ..Default::default() };
            tensors.push(tflite::Tensor::create(&mut fb, &args));
        }
        let mut ops = vec![];
        for n in &self.nodes {
            let (ty, opts) = write_opts(&mut fb, &n.opts);
            let args = tflite::OperatorArgs {
                opcode_index: n.opcode as u32,
                inputs: Some(fb.create_vector(&n.inputs)),
                outputs: Some(fb.create_vector(&n.outputs)),
                builtin_options_type: ty,
                builtin_options: opts,
                custom_options: n.custom_options.as_ref().map(|c| fb.create_vector(c)),
                ..Default::default()
            };
            ops.push(tflite::Operator::create(&mut fb, &args));
        }
        let codes: Vec<WIPOffset<tflite::OperatorCode>> = self
            .opcodes
            .iter()
            .map(|c| {
                let custom_code = c.custom.as_ref().map(|s| fb.create_string(s));
                let args = tflite::OperatorCodeArgs {
                    deprecated_builtin_code: c.code.min(BuiltinOperator::PLACEHOLDER_FOR_GREATER_OP_CODES.0) as i8,
                    custom_code,
                    version: c.version,
                    builtin_code: BuiltinOperator(c.code),
                };
                tflite::OperatorCode::create(&mut fb, &args)
            })
            .collect();
        let sg_args = tflite::SubGraphArgs {
            tensors: Some(fb.create_vector(&tensors)),
            inputs: Some(fb.create_vector(&self.inputs)),
            outputs: Some(fb.create_vector(&self.outputs)),
            operators: Some(fb.create_vector(&ops)),
            name: Some(fb.create_string("main")),
        };
        let sg = tflite::SubGraph::create(&mut fb, &sg_args);
        let model_args = tflite::ModelArgs {
            version: self.version,
            operator_codes: Some(fb.create_vector(&codes)),
            subgraphs: Some(fb.create_vector(&[sg])),
            description: Some(fb.create_string("prepared by spritegraph (learned::prepare)")),
            buffers: Some(fb.create_vector(&buffers)),
            ..Default::default()
        };
        let model = tflite::Model::create(&mut fb, &model_args);
        tflite::finish_model_buffer(&mut fb, model);
        fb.finished_data().to_vec()
    }
}

fn write_opts<'a>(fb: &mut flatbuffers::FlatBufferBuilder<'a>, o: &Opts) -> (BuiltinOptions, Option<flatbuffers::WIPOffset<flatbuffers::UnionWIPOffset>>) {
    use tflite::*;
    match *o {
        Opts::None => (BuiltinOptions::NONE, None),
        Opts::Conv { padding, stride, act, dilation } => {
            let a = Conv2DOptionsArgs { padding, stride_w: stride.0, stride_h: stride.1, fused_activation_function: act, dilation_w_factor: dilation.0, dilation_h_factor: dilation.1 };
            (BuiltinOptions::Conv2DOptions, Some(Conv2DOptions::create(fb, &a).as_union_value()))
        }
        Opts::Depthwise { padding, stride, multiplier, act, dilation } => {
            let a = DepthwiseConv2DOptionsArgs {
                padding,
                stride_w: stride.0,
                stride_h: stride.1,
                depth_multiplier: multiplier,
                fused_activation_function: act,
                dilation_w_factor: dilation.0,
                dilation_h_factor: dilation.1,
            };
            (BuiltinOptions::DepthwiseConv2DOptions, Some(DepthwiseConv2DOptions::create(fb, &a).as_union_value()))
        }
        Opts::Pool { padding, stride, filter, act } => {
            let a = Pool2DOptionsArgs { padding, stride_w: stride.0, stride_h: stride.1, filter_width: filter.0, filter_height: filter.1, fused_activation_function: act };
            (BuiltinOptions::Pool2DOptions, Some(Pool2DOptions::create(fb, &a).as_union_value()))
        }
        Opts::Add { act } => {
            let a = AddOptionsArgs { fused_activation_function: act, pot_scale_int16: true };
            (BuiltinOptions::AddOptions, Some(AddOptions::create(fb, &a).as_union_value()))
        }
        Opts::Mul { act } => {
            let a = MulOptionsArgs { fused_activation_function: act };
            (BuiltinOptions::MulOptions, Some(MulOptions::create(fb, &a).as_union_value()))
        }
        Opts::Sub { act } => {
            let a = SubOptionsArgs { fused_activation_function: act, pot_scale_int16: true };
            (BuiltinOptions::SubOptions, Some(SubOptions::create(fb, &a).as_union_value()))
        }
        Opts::Concat { axis, act } => {
            let a = ConcatenationOptionsArgs { axis, fused_activation_function: act };
            (BuiltinOptions::ConcatenationOptions, Some(ConcatenationOptions::create(fb, &a).as_union_value()))
        }
        Opts::Resize { align_corners, half_pixel } => {
            let a = ResizeBilinearOptionsArgs { align_corners, half_pixel_centers: half_pixel };
            (BuiltinOptions::ResizeBilinearOptions, Some(ResizeBilinearOptions::create(fb, &a).as_union_value()))
        }
        Opts::Reshape { ref new_shape } => {
            let new_shape = new_shape.as_ref().map(|s| fb.create_vector(s));
            let a = ReshapeOptionsArgs { new_shape };
            (BuiltinOptions::ReshapeOptions, Some(ReshapeOptions::create(fb, &a).as_union_value()))
        }
        Opts::Reducer { keep_dims } => {
            let a = ReducerOptionsArgs { keep_dims };
            (BuiltinOptions::ReducerOptions, Some(ReducerOptions::create(fb, &a).as_union_value()))
        }
        Opts::Empty(t) => {
            let start = fb.start_table();
            let table = fb.end_table(start);
            (t, Some(table.as_union_value()))
        }
    }
}

/// IEEE 754 half → single precision (normals, subnormals, infinities and NaN).
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let mant = (h & 0x3ff) as u32;
    match exp {
        0 => sign * mant as f32 * 2f32.powi(-24),
        31 if mant == 0 => sign * f32::INFINITY,
        31 => f32::NAN,
        _ => f32::from_bits(((h as u32 & 0x8000) << 16) | (((exp + 127 - 15) as u32) << 23) | (mant << 13)),
    }
}

#[cfg(test)]
mod tests {
    use super::f16_to_f32;

    #[test]
    fn f16_conversion() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x7bff), 65504.0);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert!(f16_to_f32(0x7e00).is_nan());
    }
}
