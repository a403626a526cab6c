//! The Seq2Seq LSTM predictor: inference on faer, training (feature `train`) on burn.
//!
//! The learned predictor of the paper's experiments: an encoder LSTM reads the observed
//! displacements, a decoder LSTM started from the encoder's state produces the future
//! displacements one at a time, each fed back as the next input:
//!
//! ```text
//! d_k = p_k - p_{k-1}                          k = 1..n-1     (observed displacements)
//! (h, c) = LSTM_enc(relu(W_e d_k + b_e), (h, c))   k = 1..n-1,  (h, c)_0 = 0
//! u_0 = d_{n-1}
//! (h, c) = LSTM_dec(relu(W_d u_{k-1} + b_d), (h, c)),  u_k = u_{k-1} + W_o h + b_o   k = 1..K
//! p_{n-1+k} = p_{n-1} + u_1 + ... + u_k
//!
//! LSTM cell, gates fused:  [i f g o] = [x h] [W_x; W_h] + b
//!                          c' = sigmoid(f) c + sigmoid(i) tanh(g),  h' = sigmoid(o) tanh(c')
//! ```
//!
//! The residual `u_k = u_{k-1} + W_o h` makes an untrained network a constant-velocity model;
//! training learns the corrections.
//!
//! **Inference** ([`LstmPredictor`]) runs every pedestrian of a frame as one batch: per time
//! step, one faer GEMM of the batch's `[x h]` rows (`B x (E+H)`) against the stacked gate
//! weights (`(E+H) x 4H`), then the gate nonlinearities over contiguous gate blocks, all in
//! `f32` like the trained model; a large batch runs in parts of rows on rayon's pool, with the
//! same bits as on one thread ([`LstmPredictor::with_parallel`]). It needs faer, safetensors
//! and rayon, not burn.
//!
//! **Training** (`train` feature, burn 0.22 flex backend on the CPU, `train()`): the loss is
//! the mean squared coordinate error over the `K` horizons and both axes (half the mean
//! squared Euclidean error, in m^2); Adam with a cosine learning-rate
//! decay, gradient-norm clipping and random rotations of every sample, every random choice
//! from one seed. The trained weights come back as an [`LstmPredictor`].
//!
//! **Files.** Weights are safetensors (`F32` tensors `encoder_embed.weight [2, E]`,
//! `encoder_embed.bias [E]`, `encoder.input.weight [E, 4H]`, `encoder.input.bias [4H]`,
//! `encoder.recurrent.weight [H, 4H]`, the same for `decoder_embed`/`decoder`, `head.weight
//! [H, 2]`, `head.bias [2]`; a linear layer computes `x W + b`) with the architecture in the
//! metadata (`cpnav.hidden`, `cpnav.embed`) and any other `cpnav.*` entries (held-out scene,
//! training configuration). The five leave-one-scene-out models are compiled into the crate:
//! [`LstmPredictor::shipped`].

mod activation;
#[cfg(feature = "train")]
mod train;

#[cfg(feature = "train")]
pub use train::{BurnLstm, TrainConfig, train};

use crate::error::{PredictError, Result};
use crate::predictor::{Predictor, check_input};
use crate::scene::Scene;
use cpnav_conformal::Point2;
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Sizes of the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Architecture {
    /// LSTM hidden size `H`.
    pub hidden: usize,
    /// Size `E` of the displacement embedding fed to the LSTMs.
    pub embed: usize,
}

impl Default for Architecture {
    fn default() -> Self {
        Architecture {
            hidden: 64,
            embed: 32,
        }
    }
}

/// The largest hidden or embedding size a network may have: what
/// [`LstmPredictor::untrained`], `train` (feature `train`) and a model file
/// ([`LstmPredictor::from_bytes`]) accept. With both at 4096 the weights take about 1 GiB
/// (two LSTMs of `4 H (E + H)` weights each); the shipped models use 64 and 32.
pub const MAX_LAYER_SIZE: usize = 4096;

impl Architecture {
    /// Checks that both sizes are in `1..=MAX_LAYER_SIZE`.
    ///
    /// # Errors
    /// [`PredictError::Parameter`] naming `hidden` or `embed`.
    pub fn check(&self) -> Result<()> {
        for (name, value) in [("hidden", self.hidden), ("embed", self.embed)] {
            if !(1..=MAX_LAYER_SIZE).contains(&value) {
                return Err(PredictError::parameter(
                    name,
                    value,
                    format!("must be in 1..={MAX_LAYER_SIZE}"),
                ));
            }
        }
        Ok(())
    }
}

/// What a model file says about itself (the safetensors metadata).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ModelInfo {
    /// Every `cpnav.*` metadata entry but the architecture, e.g. `cpnav.held_out = eth`.
    pub entries: HashMap<String, String>,
}

/// A linear layer `y = x W + b`, `W` stored row-major `[d_in, d_out]` as in the file.
#[derive(Debug, Clone, PartialEq)]
struct Dense {
    d_in: usize,
    d_out: usize,
    weight: Vec<f32>,
    bias: Vec<f32>,
}

/// One LSTM cell: the stacked gate weights `[W_x; W_h]^T` (`4H x (E+H)`, column-major for
/// faer, so a GEMM runs along the 4H gates) and the gate bias.
#[derive(Debug, Clone, PartialEq)]
struct Cell {
    /// Column-major `4H x (E + H)`: entry `(g, j)` at `g + 4H j`.
    stacked: Vec<f32>,
    /// `W_x` row-major `[E, 4H]` as in the file.
    input: Vec<f32>,
    /// `W_h` row-major `[H, 4H]` as in the file.
    recurrent: Vec<f32>,
    bias: Vec<f32>,
}

impl Cell {
    fn new(
        embed: usize,
        hidden: usize,
        input: Vec<f32>,
        recurrent: Vec<f32>,
        bias: Vec<f32>,
    ) -> Self {
        let gates = 4 * hidden;
        let mut stacked = vec![0.0; gates * (embed + hidden)];
        for j in 0..embed + hidden {
            let row = if j < embed {
                &input[j * gates..(j + 1) * gates]
            } else {
                &recurrent[(j - embed) * gates..(j - embed + 1) * gates]
            };
            stacked[j * gates..(j + 1) * gates].copy_from_slice(row);
        }
        Cell {
            stacked,
            input,
            recurrent,
            bias,
        }
    }
}

/// The weights of the whole network.
#[derive(Debug, Clone, PartialEq)]
struct Network {
    arch: Architecture,
    encoder_embed: Dense,
    encoder: Cell,
    decoder_embed: Dense,
    decoder: Cell,
    head: Dense,
}

/// Working memory of one batched forward pass, one contiguous column per pedestrian (all
/// column-major with `B` columns).
struct Buffers {
    b: usize,
    /// `[x; h]` per pedestrian: `(E + H) x B`.
    z: Vec<f32>,
    /// Gates `[i f g o]` per pedestrian: `4H x B`.
    gates: Vec<f32>,
    /// Cell state: `H x B`.
    c: Vec<f32>,
    /// The head's output `h W_o + b_o`: `2 x B`.
    head: Vec<f32>,
}

impl Network {
    /// `relu(dense(x))` into the first `E` rows of every column of `z`.
    fn embed(&self, dense: &Dense, x: &[[f32; 2]], z: &mut [f32]) {
        let rows = self.arch.embed + self.arch.hidden;
        let (w0, w1) = dense.weight.split_at(dense.d_out);
        for (col, xr) in z.chunks_exact_mut(rows).zip(x) {
            for (((zj, a), b), bias) in col[..dense.d_out]
                .iter_mut()
                .zip(w0)
                .zip(w1)
                .zip(&dense.bias)
            {
                *zj = (xr[0] * a + xr[1] * b + bias).max(0.0);
            }
        }
    }

    /// One cell step on the `[x; h]` columns of `buf`, updating `c` and the `h` rows of `z`.
    /// `first`: the state is still zero, so the GEMM skips the recurrent half.
    fn step(&self, cell: &Cell, buf: &mut Buffers, first: bool) {
        let (b, e, h) = (buf.b, self.arch.embed, self.arch.hidden);
        let g4 = 4 * h;
        // gates = bias, then += [W_x; W_h]^T [x; h]: one GEMM along the 4H gates
        for col in buf.gates.chunks_exact_mut(g4) {
            col.copy_from_slice(&cell.bias);
        }
        let k = if first { e } else { e + h };
        let w = MatRef::from_column_major_slice(&cell.stacked, g4, e + h).subcols(0, k);
        let z = MatRef::from_column_major_slice(&buf.z, e + h, b).subrows(0, k);
        let gates = MatMut::from_column_major_slice_mut(&mut buf.gates, g4, b);
        matmul(gates, Accum::Add, w, z, 1.0f32, Par::Seq);
        // the activations are about a fifth of the time: compiled for the widest SIMD the CPU has
        // (pulp detects AVX2/FMA at run time; the same IEEE operations, so the same bits,
        // everywhere)
        pulp::Arch::new().dispatch(activation::CellStep {
            gates: &buf.gates,
            c: &mut buf.c,
            z: &mut buf.z,
            embed: e,
            hidden: h,
        });
    }

    /// `u += h W_o + b_o` for every pedestrian: a `2 x H` by `H x B` GEMM on the `h` rows.
    fn head_update(&self, buf: &mut Buffers, u: &mut [[f32; 2]]) {
        let (b, e, h) = (buf.b, self.arch.embed, self.arch.hidden);
        for col in buf.head.chunks_exact_mut(2) {
            col.copy_from_slice(&self.head.bias);
        }
        // W_o row-major [H, 2] is W_o^T column-major 2 x H
        let w = MatRef::from_column_major_slice(&self.head.weight, 2, h);
        let hid = MatRef::from_column_major_slice(&buf.z, e + h, b).subrows(e, h);
        let out = MatMut::from_column_major_slice_mut(&mut buf.head, 2, b);
        matmul(out, Accum::Add, w, hid, 1.0f32, Par::Seq);
        for (ur, d) in u.iter_mut().zip(buf.head.chunks_exact(2)) {
            ur[0] += d[0];
            ur[1] += d[1];
        }
    }

    /// `disp[r]`: the observed displacements of row `r` (all the same length); returns the
    /// positions at horizons `1..=horizon` relative to the last observed one, `[r][k]`.
    fn forward(&self, disp: &[Vec<[f32; 2]>], horizon: usize) -> Vec<Vec<[f32; 2]>> {
        let b = disp.len();
        let (e, h) = (self.arch.embed, self.arch.hidden);
        let steps = disp.first().map_or(0, Vec::len);
        let mut buf = Buffers {
            b,
            z: vec![0.0; b * (e + h)],
            gates: vec![0.0; b * 4 * h],
            c: vec![0.0; b * h],
            head: vec![0.0; 2 * b],
        };
        let mut u = vec![[0.0f32; 2]; b];
        let mut x = vec![[0.0f32; 2]; b];
        for k in 0..steps {
            for (xr, d) in x.iter_mut().zip(disp) {
                *xr = d[k];
            }
            self.embed(&self.encoder_embed, &x, &mut buf.z);
            self.step(&self.encoder, &mut buf, k == 0);
            u.copy_from_slice(&x);
        }
        let mut pos = vec![[0.0f32; 2]; b];
        let mut out = vec![Vec::with_capacity(horizon); b];
        for _ in 0..horizon {
            self.embed(&self.decoder_embed, &u, &mut buf.z);
            self.step(&self.decoder, &mut buf, false);
            self.head_update(&mut buf, &mut u);
            for ((p, ur), o) in pos.iter_mut().zip(&u).zip(&mut out) {
                p[0] += ur[0];
                p[1] += ur[1];
                o.push(*p);
            }
        }
        out
    }

    /// The tensors by their file names, row-major, with their shapes.
    fn tensors(&self) -> Vec<(String, Vec<usize>, &[f32])> {
        let mut out = Vec::new();
        for (name, d) in [
            ("encoder_embed", &self.encoder_embed),
            ("decoder_embed", &self.decoder_embed),
            ("head", &self.head),
        ] {
            out.push((
                format!("{name}.weight"),
                vec![d.d_in, d.d_out],
                &d.weight[..],
            ));
            out.push((format!("{name}.bias"), vec![d.d_out], &d.bias[..]));
        }
        let (e, h) = (self.arch.embed, self.arch.hidden);
        for (name, c) in [("encoder", &self.encoder), ("decoder", &self.decoder)] {
            out.push((format!("{name}.input.weight"), vec![e, 4 * h], &c.input[..]));
            out.push((format!("{name}.input.bias"), vec![4 * h], &c.bias[..]));
            out.push((
                format!("{name}.recurrent.weight"),
                vec![h, 4 * h],
                &c.recurrent[..],
            ));
        }
        out
    }

    /// The initial weights of training: uniform in `+-1/sqrt(fan)` from `ChaCha8Rng(seed)`,
    /// forget-gate bias `+1`, and a head 100 times smaller (so the untrained model is close to
    /// constant velocity). The draw order is part of the format of `train` (same seed, same
    /// model).
    fn init(arch: Architecture, seed: u64) -> Self {
        fn uniform(rng: &mut ChaCha8Rng, n: usize, k: f64) -> Vec<f32> {
            (0..n).map(|_| rng.random_range(-k..k) as f32).collect()
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (e, h) = (arch.embed, arch.hidden);
        let k2 = 1.0 / 2.0f64.sqrt();
        let dense = |rng: &mut ChaCha8Rng| Dense {
            d_in: 2,
            d_out: e,
            weight: uniform(rng, 2 * e, k2),
            bias: uniform(rng, e, k2),
        };
        let cell = |rng: &mut ChaCha8Rng| {
            let k = 1.0 / (h as f64).sqrt();
            let mut bias = uniform(rng, 4 * h, k);
            bias[h..2 * h].iter_mut().for_each(|b| *b += 1.0);
            let input = uniform(rng, e * 4 * h, k);
            let recurrent = uniform(rng, h * 4 * h, k);
            Cell::new(e, h, input, recurrent, bias)
        };
        let encoder_embed = dense(&mut rng);
        let encoder = cell(&mut rng);
        let decoder_embed = dense(&mut rng);
        let decoder = cell(&mut rng);
        let kh = 0.01 / (h as f64).sqrt();
        let head = Dense {
            d_in: h,
            d_out: 2,
            weight: uniform(&mut rng, h * 2, kh),
            bias: vec![0.0; 2],
        };
        Network {
            arch,
            encoder_embed,
            encoder,
            decoder_embed,
            decoder,
            head,
        }
    }
}

/// A Seq2Seq LSTM ready to predict (faer, `f32`, one batch per frame).
#[derive(Debug, Clone, PartialEq)]
pub struct LstmPredictor {
    net: Network,
    info: ModelInfo,
    /// Run a large batch in parts on rayon's pool (see [`LstmPredictor::with_parallel`]).
    parallel: bool,
}

/// A batch is split into parts of at least this many rows, one per thread of rayon's pool: a
/// row costs about 15 us of one core, a part's hand-over a few, so the 15 pedestrians of a
/// HOTEL frame already run in two parts (0.23 -> 0.14 ms, `benches/inference.rs`).
const MIN_ROWS_PER_PART: usize = 6;

fn model_error(file: &Path, message: impl std::fmt::Display) -> PredictError {
    PredictError::Model {
        file: file.to_path_buf(),
        message: message.to_string(),
    }
}

/// The five shipped leave-one-scene-out models, compiled in.
const SHIPPED: [(Scene, &[u8]); 5] = [
    (
        Scene::Eth,
        include_bytes!("../../models/lstm-eth.safetensors"),
    ),
    (
        Scene::Hotel,
        include_bytes!("../../models/lstm-hotel.safetensors"),
    ),
    (
        Scene::Univ,
        include_bytes!("../../models/lstm-univ.safetensors"),
    ),
    (
        Scene::Zara1,
        include_bytes!("../../models/lstm-zara1.safetensors"),
    ),
    (
        Scene::Zara2,
        include_bytes!("../../models/lstm-zara2.safetensors"),
    ),
];

impl LstmPredictor {
    /// An untrained network (weights from `seed`, as training starts): it predicts almost
    /// constant velocity.
    ///
    /// # Errors
    /// [`PredictError::Parameter`] for a size outside `1..=MAX_LAYER_SIZE`
    /// ([`Architecture::check`]).
    pub fn untrained(architecture: Architecture, seed: u64) -> Result<Self> {
        architecture.check()?;
        Ok(LstmPredictor {
            net: Network::init(architecture, seed),
            info: ModelInfo::default(),
            parallel: true,
        })
    }

    /// The shipped model trained on every scene but `held_out` (3000 Adam steps, seed 1; see
    /// `docs/predict.md`), compiled into the crate, so it needs no file at run time.
    ///
    /// # Example
    /// ```
    /// use cpnav_predict::{Predictor, Scene, lstm::LstmPredictor};
    /// let m = LstmPredictor::shipped(Scene::Hotel);
    /// assert_eq!(m.info().entries.get("cpnav.held_out").map(String::as_str), Some("hotel"));
    /// let walk: Vec<[f64; 2]> = (0..8).map(|t| [0.4 * t as f64, 0.0]).collect();
    /// let p = m.predict(&walk, 12)?;
    /// assert!((p[0][0] - 3.2).abs() < 0.2 && p[0][1].abs() < 0.2); // about one more step
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    pub fn shipped(held_out: Scene) -> Self {
        let bytes = SHIPPED
            .iter()
            .find(|(s, _)| *s == held_out)
            .map_or(&[][..], |(_, b)| b);
        Self::from_bytes(bytes, Path::new(&held_out.model_file_name()))
            .unwrap_or_else(|e| unreachable!("the shipped model is valid (tested): {e}"))
    }

    /// The network sizes.
    pub fn architecture(&self) -> Architecture {
        self.net.arch
    }

    /// The metadata of the model.
    pub fn info(&self) -> &ModelInfo {
        &self.info
    }

    /// Adds a `cpnav.<key>` metadata entry (saved with the weights).
    pub fn set_info(&mut self, key: &str, value: impl Into<String>) {
        self.info
            .entries
            .insert(format!("cpnav.{key}"), value.into());
    }

    /// Number of parameters.
    pub fn num_params(&self) -> usize {
        self.net.tensors().iter().map(|(_, _, v)| v.len()).sum()
    }

    /// Every weight tensor by its name in the file (`encoder.input.weight`, ...), row-major:
    /// the comparison key for bit-exact round trips.
    pub fn parameters(&self) -> BTreeMap<String, Vec<f32>> {
        self.net
            .tensors()
            .into_iter()
            .map(|(name, _, v)| (name, v.to_vec()))
            .collect()
    }

    /// The safetensors bytes of the weights and metadata.
    ///
    /// # Errors
    /// [`PredictError::Model`] if the serialiser fails.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let tensors = self.net.tensors();
        let raw: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
            .into_iter()
            .map(|(n, s, v)| (n, s, v.iter().flat_map(|x| x.to_le_bytes()).collect()))
            .collect();
        let mem = Path::new("<memory>");
        let views = raw
            .iter()
            .map(|(n, s, b)| {
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b)
                    .map(|v| (n.clone(), v))
            })
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| model_error(mem, e))?;
        let mut meta: Vec<(String, String)> = self
            .info
            .entries
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        meta.push(("cpnav.hidden".into(), self.net.arch.hidden.to_string()));
        meta.push(("cpnav.embed".into(), self.net.arch.embed.to_string()));
        meta.push(("format".into(), "safetensors".into()));
        let bytes = safetensors::serialize(views, Some(meta.into_iter().collect()))
            .map_err(|e| model_error(mem, e))?;
        sorted_header(&bytes).ok_or_else(|| model_error(mem, "safetensors wrote no JSON header"))
    }

    /// Saves the weights and metadata as safetensors (overwrites `path`); the same model
    /// gives the same bytes.
    ///
    /// # Errors
    /// [`PredictError::Io`] naming the file, or [`PredictError::Model`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.to_bytes()?;
        std::fs::write(path, bytes).map_err(|source| PredictError::Io {
            file: path.to_path_buf(),
            source,
        })
    }

    /// Loads a model file (as written by [`LstmPredictor::save`] or by burn's safetensors
    /// store during training).
    ///
    /// # Errors
    /// [`PredictError::Io`] if it cannot be read; [`PredictError::Model`] naming the file when
    /// it is not safetensors, lacks the architecture metadata or a tensor, has an extra tensor,
    /// a tensor of another shape or type, or a non-finite weight.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_bytes(&read_model_file(path)?, path)
    }

    /// Loads a model from safetensors bytes; `label` names it in errors.
    ///
    /// # Errors
    /// As [`LstmPredictor::load`].
    pub fn from_bytes(bytes: &[u8], label: impl AsRef<Path>) -> Result<Self> {
        let label: PathBuf = label.as_ref().to_path_buf();
        let err = |m: String| model_error(&label, m);
        let (_, header) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| err(format!("not a safetensors file ({e})")))?;
        let meta: HashMap<String, String> = header
            .metadata()
            .as_ref()
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default();
        let get = |k: &str| -> Result<usize> {
            meta.get(k)
                .and_then(|v| v.parse::<usize>().ok())
                .filter(|&v| (1..=MAX_LAYER_SIZE).contains(&v))
                .ok_or_else(|| {
                    err(format!(
                        "metadata {k} missing or not in 1..={MAX_LAYER_SIZE}"
                    ))
                })
        };
        let arch = Architecture {
            hidden: get("cpnav.hidden")?,
            embed: get("cpnav.embed")?,
        };
        let file = safetensors::SafeTensors::deserialize(bytes)
            .map_err(|e| err(format!("not a safetensors file ({e})")))?;
        let (e, h) = (arch.embed, arch.hidden);
        let expected: [(&str, Vec<usize>); 12] = [
            ("encoder_embed.weight", vec![2, e]),
            ("encoder_embed.bias", vec![e]),
            ("encoder.input.weight", vec![e, 4 * h]),
            ("encoder.input.bias", vec![4 * h]),
            ("encoder.recurrent.weight", vec![h, 4 * h]),
            ("decoder_embed.weight", vec![2, e]),
            ("decoder_embed.bias", vec![e]),
            ("decoder.input.weight", vec![e, 4 * h]),
            ("decoder.input.bias", vec![4 * h]),
            ("decoder.recurrent.weight", vec![h, 4 * h]),
            ("head.weight", vec![h, 2]),
            ("head.bias", vec![2]),
        ];
        if let Some(extra) = file
            .names()
            .into_iter()
            .find(|n| !expected.iter().any(|(x, _)| x == n))
        {
            return Err(err(format!("unexpected tensor {extra}")));
        }
        let mut read: HashMap<&str, Vec<f32>> = HashMap::new();
        for (name, shape) in &expected {
            let t = file
                .tensor(name)
                .map_err(|_| err(format!("tensor {name} is missing")))?;
            if t.dtype() != safetensors::Dtype::F32 || t.shape() != shape.as_slice() {
                return Err(err(format!(
                    "tensor {name} is {:?} {:?}, expected F32 {shape:?}",
                    t.dtype(),
                    t.shape()
                )));
            }
            let v: Vec<f32> = t
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            if v.iter().any(|x| !x.is_finite()) {
                return Err(err(format!("tensor {name} has a non-finite weight")));
            }
            read.insert(name, v);
        }
        let mut take = |n: &str| read.remove(n).unwrap_or_default();
        let dense = |d_in, d_out, weight, bias| Dense {
            d_in,
            d_out,
            weight,
            bias,
        };
        let net = Network {
            arch,
            encoder_embed: dense(
                2,
                e,
                take("encoder_embed.weight"),
                take("encoder_embed.bias"),
            ),
            encoder: Cell::new(
                e,
                h,
                take("encoder.input.weight"),
                take("encoder.recurrent.weight"),
                take("encoder.input.bias"),
            ),
            decoder_embed: dense(
                2,
                e,
                take("decoder_embed.weight"),
                take("decoder_embed.bias"),
            ),
            decoder: Cell::new(
                e,
                h,
                take("decoder.input.weight"),
                take("decoder.recurrent.weight"),
                take("decoder.input.bias"),
            ),
            head: dense(h, 2, take("head.weight"), take("head.bias")),
        };
        let info = ModelInfo {
            entries: meta
                .into_iter()
                .filter(|(k, _)| {
                    k.starts_with("cpnav.") && k != "cpnav.hidden" && k != "cpnav.embed"
                })
                .collect(),
        };
        Ok(LstmPredictor {
            net,
            info,
            parallel: true,
        })
    }

    /// The same model, with a large batch run in parts on rayon's thread pool (`true`, the
    /// default; the pool's size follows `RAYON_NUM_THREADS`) or all on the calling thread.
    /// A part has at least 6 rows, and every row is computed by the same operations in the
    /// same order whatever the split, so the predictions are bit-identical either way.
    ///
    /// ```
    /// use cpnav_predict::{Predictor, Scene, lstm::LstmPredictor};
    /// let walks: Vec<Vec<[f64; 2]>> = (0..40)
    ///     .map(|i| (0..8).map(|t| [0.4 * t as f64, 0.1 * i as f64]).collect())
    ///     .collect();
    /// let pool = LstmPredictor::shipped(Scene::Univ);
    /// let one = pool.clone().with_parallel(false);
    /// assert_eq!(pool.predict_batch(&walks, 12)?, one.predict_batch(&walks, 12)?);
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    #[must_use]
    pub fn with_parallel(mut self, parallel: bool) -> Self {
        self.parallel = parallel;
        self
    }

    /// [`Network::forward`], in parts of contiguous rows on rayon's pool when the batch is
    /// large enough.
    fn forward_parts(&self, disp: &[Vec<[f32; 2]>], horizon: usize) -> Vec<Vec<[f32; 2]>> {
        let parts = if self.parallel {
            rayon::current_num_threads().min(disp.len() / MIN_ROWS_PER_PART)
        } else {
            1
        };
        if parts <= 1 {
            return self.net.forward(disp, horizon);
        }
        use rayon::prelude::*;
        // balanced parts of n / parts or one more rows, each at least MIN_ROWS_PER_PART:
        // chunks of ceil(n / parts) could leave a last part of one row (43 rows on 7
        // threads: 7 x 6 + 1), which faer computes as a matrix-vector product, summed in
        // another order than the GEMM of the others (not bit-identical)
        let (base, extra) = (disp.len() / parts, disp.len() % parts);
        let ranges: Vec<std::ops::Range<usize>> = (0..parts)
            .map(|k| {
                let start = k * base + k.min(extra);
                start..start + base + usize::from(k < extra)
            })
            .collect();
        ranges
            .into_par_iter()
            .flat_map_iter(|r| self.net.forward(&disp[r], horizon))
            .collect()
    }

    fn predict_same_length(&self, observed: &[&Vec<Point2>], horizon: usize) -> Vec<Vec<Point2>> {
        let disp: Vec<Vec<[f32; 2]>> = observed
            .iter()
            .map(|o| {
                o.windows(2)
                    .map(|w| [(w[1][0] - w[0][0]) as f32, (w[1][1] - w[0][1]) as f32])
                    .collect()
            })
            .collect();
        let rel = self.forward_parts(&disp, horizon);
        observed
            .iter()
            .zip(rel)
            .map(|(o, r)| {
                let last = o[o.len() - 1];
                r.iter()
                    .map(|p| [last[0] + f64::from(p[0]), last[1] + f64::from(p[1])])
                    .collect()
            })
            .collect()
    }
}

impl Predictor for LstmPredictor {
    fn trained_observe(&self) -> Option<usize> {
        self.info.entries.get("cpnav.observe")?.parse().ok()
    }

    fn predict(&self, observed: &[Point2], horizon: usize) -> Result<Vec<Point2>> {
        let mut out = self.predict_batch(&[observed.to_vec()], horizon)?;
        out.pop()
            .ok_or_else(|| PredictError::BadOutput("empty batch".into()))
    }

    fn predict_batch(&self, observed: &[Vec<Point2>], horizon: usize) -> Result<Vec<Vec<Point2>>> {
        for (i, o) in observed.iter().enumerate() {
            check_input(o, 2, horizon)?;
            // the model runs in f32: a step beyond its range would be infinite there, turn
            // the gates to NaN and come out, through the clamped exp, as a finite prediction
            if let Some(j) = o.windows(2).position(|w| {
                !((w[1][0] - w[0][0]) as f32).is_finite()
                    || !((w[1][1] - w[0][1]) as f32).is_finite()
            }) {
                return Err(PredictError::BadInput(format!(
                    "history {i}: the step from position {j} to {} is beyond the model's f32 range",
                    j + 1
                )));
            }
        }
        let mut out: Vec<Vec<Point2>> = vec![Vec::new(); observed.len()];
        // one forward pass per history length (usually one)
        let mut by_len: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for (i, o) in observed.iter().enumerate() {
            by_len.entry(o.len()).or_default().push(i);
        }
        for idx in by_len.values() {
            let group: Vec<&Vec<Point2>> = idx.iter().map(|&i| &observed[i]).collect();
            for (&i, p) in idx.iter().zip(self.predict_same_length(&group, horizon)) {
                out[i] = p;
            }
        }
        for p in &out {
            crate::predictor::check_output(p, horizon)?;
        }
        Ok(out)
    }
}

/// A model file's bytes, read whole under the file cap (`cpnav_conformal::input`): the one
/// read of both loaders, this crate's and the `train` feature's burn one.
pub(crate) fn read_model_file(path: &Path) -> Result<Vec<u8>> {
    cpnav_conformal::input::read_bounded(path, cpnav_conformal::input::MAX_FILE_BYTES).map_err(
        |source| PredictError::Io {
            file: path.to_path_buf(),
            source,
        },
    )
}

/// The safetensors file `bytes` with its JSON header's keys in sorted order, the
/// `__metadata__` ones included, padded with spaces to 8 bytes as safetensors pads it.
/// `safetensors::serialize` writes the metadata in a `HashMap`'s order, which changes from
/// run to run: the same model gave different bytes. `None` if `bytes` has no valid header.
fn sorted_header(bytes: &[u8]) -> Option<Vec<u8>> {
    use std::collections::BTreeMap;
    let n = usize::try_from(u64::from_le_bytes(bytes.get(..8)?.try_into().ok()?)).ok()?;
    let end = n.checked_add(8)?;
    let header: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(bytes.get(8..end)?).ok()?;
    // BTreeMaps serialise in key order whatever serde_json's features
    let header: BTreeMap<String, serde_json::Value> = header
        .into_iter()
        .map(|(k, v)| {
            let v = match v {
                serde_json::Value::Object(m) => serde_json::to_value(
                    m.into_iter()
                        .collect::<BTreeMap<String, serde_json::Value>>(),
                )
                .ok()?,
                other => other,
            };
            Some((k, v))
        })
        .collect::<Option<_>>()?;
    let mut text = serde_json::to_vec(&header).ok()?;
    text.resize(text.len().next_multiple_of(8), b' ');
    let mut out = Vec::with_capacity(8 + text.len() + bytes.len() - end);
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    out.extend_from_slice(&bytes[end..]);
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predictor::ConstantVelocity;

    fn walk(v: [f64; 2], n: usize) -> Vec<Point2> {
        (0..n).map(|t| [v[0] * t as f64, v[1] * t as f64]).collect()
    }

    #[test]
    fn the_shipped_models_say_how_many_positions_they_learned_from() {
        for scene in crate::Scene::ALL {
            assert_eq!(LstmPredictor::shipped(scene).trained_observe(), Some(8));
        }
        assert_eq!(ConstantVelocity.trained_observe(), None);
    }

    #[test]
    fn a_step_beyond_f32_is_refused_not_absorbed() {
        let m = LstmPredictor::shipped(crate::Scene::Eth);
        let mut far = vec![[0.0, 0.0]; 8];
        for p in &mut far[1..] {
            p[0] = 1e39;
        }
        let e = m.predict(&far, 12).unwrap_err().to_string();
        assert!(
            e.contains("from position 0 to 1") && e.contains("f32"),
            "{e}"
        );
        // the same walk within f32's range is fine
        let near: Vec<Point2> = (0..8).map(|t| [1e30 * f64::from(t), 0.0]).collect();
        assert!(m.predict(&near, 12).is_ok());
    }

    #[test]
    fn the_same_model_gives_the_same_bytes() {
        let mut m = LstmPredictor::untrained(
            Architecture {
                hidden: 4,
                embed: 2,
            },
            3,
        )
        .unwrap();
        for (k, v) in [("b", "2"), ("a", "1"), ("z", "26"), ("held_out", "eth")] {
            m.set_info(k, v);
        }
        // each save builds a new HashMap of metadata, with its own random order
        let first = m.to_bytes().unwrap();
        for _ in 0..16 {
            assert!(m.to_bytes().unwrap() == first);
        }
        assert_eq!(LstmPredictor::from_bytes(&first, "m").unwrap(), m);
        let n = u64::from_le_bytes(first[..8].try_into().unwrap()) as usize;
        assert_eq!(n % 8, 0);
        let header = std::str::from_utf8(&first[8..8 + n]).unwrap();
        let at = |k: &str| header.find(&format!("\"cpnav.{k}\"")).expect(k);
        assert!(at("a") < at("b") && at("b") < at("z"), "{header}");
    }

    #[test]
    fn predictions_are_bit_identical_on_any_number_of_threads() {
        // 43 rows on 7 threads were cut 7 x 6 + 1, and a part of one row is a matrix-vector
        // product in faer, summed in another order than the GEMM
        let m = LstmPredictor::shipped(crate::Scene::Univ);
        let one = m.clone().with_parallel(false);
        for n in [43, 50, 61] {
            let walks: Vec<Vec<Point2>> = (0..n)
                .map(|i| {
                    (0..8)
                        .map(|t| {
                            let t = f64::from(t);
                            [0.37 * t + 0.01 * i as f64, 0.11 * t * t - 0.2 * i as f64]
                        })
                        .collect()
                })
                .collect();
            let want = one.predict_batch(&walks, 12).unwrap();
            for threads in [2, 3, 7, 8, 16] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let got = pool.install(|| m.predict_batch(&walks, 12)).unwrap();
                assert!(got == want, "{n} rows on {threads} threads");
            }
        }
    }

    #[test]
    fn untrained_model_is_near_constant_velocity() {
        let m = LstmPredictor::untrained(
            Architecture {
                hidden: 8,
                embed: 4,
            },
            1,
        )
        .unwrap();
        let obs = walk([0.3, -0.2], 8);
        let a = m.predict(&obs, 12).unwrap();
        let b = ConstantVelocity.predict(&obs, 12).unwrap();
        for (p, q) in a.iter().zip(&b) {
            assert!((p[0] - q[0]).hypot(p[1] - q[1]) < 0.05, "{p:?} {q:?}");
        }
        assert!(m.predict(&obs[..1], 12).is_err());
    }

    #[test]
    fn untrained_refuses_sizes_outside_the_cap_naming_them() {
        for (hidden, embed, name) in [
            (0, 4, "hidden"),
            (8, 0, "embed"),
            (MAX_LAYER_SIZE + 1, 4, "hidden"),
            (8, usize::MAX, "embed"),
            (usize::MAX, usize::MAX, "hidden"),
        ] {
            let e = LstmPredictor::untrained(Architecture { hidden, embed }, 0).unwrap_err();
            assert!(
                matches!(&e, PredictError::Parameter { name: n, .. } if *n == name),
                "{hidden} {embed}: {e}"
            );
        }
        assert!(
            LstmPredictor::untrained(
                Architecture {
                    hidden: 1,
                    embed: 1
                },
                0
            )
            .is_ok()
        );
    }

    #[test]
    fn batch_rows_are_independent_and_lengths_group() {
        let m = LstmPredictor::shipped(Scene::Zara1);
        let a = walk([0.4, 0.1], 8);
        let b = walk([-0.2, 0.3], 5);
        let c = walk([0.0, -0.5], 8);
        let batch = m
            .predict_batch(&[a.clone(), b.clone(), c.clone()], 12)
            .unwrap();
        for (one, got) in [a, b, c].iter().zip(&batch) {
            let alone = m.predict(one, 12).unwrap();
            for (p, q) in alone.iter().zip(got) {
                // same arithmetic per row up to the GEMM's summation order
                assert!((p[0] - q[0]).abs() < 1e-5 && (p[1] - q[1]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn every_shipped_model_loads_and_round_trips_bit_exactly() {
        for scene in Scene::ALL {
            let m = LstmPredictor::shipped(scene);
            assert_eq!(m.architecture(), Architecture::default());
            assert_eq!(m.num_params(), 49_986);
            assert_eq!(
                m.info().entries.get("cpnav.held_out").map(String::as_str),
                Some(scene.name())
            );
            let back = LstmPredictor::from_bytes(&m.to_bytes().unwrap(), "mem").unwrap();
            assert_eq!(back, m);
        }
    }

    #[test]
    fn bad_files_are_model_errors_naming_the_file() {
        let good = LstmPredictor::shipped(Scene::Eth).to_bytes().unwrap();
        let cases: Vec<(&str, Vec<u8>)> = vec![
            ("not safetensors", b"not a model".to_vec()),
            ("truncated", good[..good.len() / 2].to_vec()),
            ("empty", Vec::new()),
        ];
        for (what, bytes) in cases {
            let e = LstmPredictor::from_bytes(&bytes, "bad.safetensors").unwrap_err();
            assert!(
                matches!(&e, PredictError::Model { file, .. } if file == Path::new("bad.safetensors")),
                "{what}: {e}"
            );
        }
        // a model without the architecture metadata
        let mut m = LstmPredictor::untrained(
            Architecture {
                hidden: 4,
                embed: 2,
            },
            0,
        )
        .unwrap();
        m.set_info("note", "x");
        let t = m.net.tensors();
        let raw: Vec<(String, Vec<usize>, Vec<u8>)> = t
            .into_iter()
            .map(|(n, s, v)| (n, s, v.iter().flat_map(|x| x.to_le_bytes()).collect()))
            .collect();
        let views: Vec<_> = raw
            .iter()
            .map(|(n, s, b)| {
                (
                    n.clone(),
                    safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b)
                        .unwrap(),
                )
            })
            .collect();
        let bytes = safetensors::serialize(views, None).unwrap();
        let e = LstmPredictor::from_bytes(&bytes, "m").unwrap_err();
        assert!(e.to_string().contains("cpnav.hidden"), "{e}");
        // a non-finite weight
        let mut net = LstmPredictor::untrained(
            Architecture {
                hidden: 4,
                embed: 2,
            },
            0,
        )
        .unwrap();
        net.net.head.bias[0] = f32::NAN;
        let e = LstmPredictor::from_bytes(&net.to_bytes().unwrap(), "m").unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }

    #[test]
    fn save_and_load_a_file() {
        let dir = std::env::temp_dir().join(format!("cpnav-lstm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut m = LstmPredictor::untrained(
            Architecture {
                hidden: 16,
                embed: 8,
            },
            3,
        )
        .unwrap();
        m.set_info("observe", "8");
        let file = dir.join("m.safetensors");
        m.save(&file).unwrap();
        assert_eq!(LstmPredictor::load(&file).unwrap(), m);
        assert!(matches!(
            LstmPredictor::load(dir.join("missing.safetensors")),
            Err(PredictError::Io { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
