//! The Seq2Seq LSTM predictor (feature `lstm`): burn 0.22, flex backend, CPU.
//!
//! The learned predictor of the paper's experiments: an encoder LSTM reads the observed
//! displacements, a decoder LSTM started from the encoder's state produces the future
//! displacements one at a time, each fed back as the next input:
//!
//! ```text
//! d_k = p_k - p_{k-1}                          k = 1..n-1     (observed displacements)
//! (h, c) = LSTM_enc(relu(W_e d_k), (h, c))     k = 1..n-1,    (h, c)_0 = 0
//! u_0 = d_{n-1}
//! (h, c) = LSTM_dec(relu(W_d u_{k-1}), (h, c)),  u_k = u_{k-1} + W_o h     k = 1..K
//! p_{n-1+k} = p_{n-1} + u_1 + ... + u_k
//! ```
//!
//! The residual `u_k = u_{k-1} + W_o h` makes an untrained network a constant-velocity model;
//! training learns the corrections. The loss is the mean squared position error over the `K`
//! horizons; training uses Adam with a cosine learning-rate decay, gradient-norm clipping and
//! random rotations of every sample, every random choice from one seed (weights are
//! initialised from `ChaCha8Rng`, not burn's global generator). Weights are stored as
//! safetensors with the architecture in the file's metadata, and load back bit-exactly.

use crate::error::{PredictError, Result};
use crate::pipeline::Sample;
use crate::predictor::{Predictor, check_input};
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::{Device, Tensor, TensorData};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use burn::tensor::activation::{relu, sigmoid};
use cpnav_conformal::Point2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One LSTM cell with fused gates: `[i f g o] = W_x x + W_h h + b`.
#[derive(Module, Debug)]
struct Cell {
    input: Linear,
    recurrent: Linear,
}

impl Cell {
    fn new(d_input: usize, hidden: usize, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let k = 1.0 / (hidden as f64).sqrt();
        let mut bias = uniform(rng, 4 * hidden, k);
        // forget gate bias +1 (Jozefowicz et al. 2015)
        bias[hidden..2 * hidden].iter_mut().for_each(|b| *b += 1.0);
        Cell {
            input: linear(
                uniform(rng, d_input * 4 * hidden, k),
                [d_input, 4 * hidden],
                Some(bias),
                device,
            ),
            recurrent: linear(
                uniform(rng, hidden * 4 * hidden, k),
                [hidden, 4 * hidden],
                None,
                device,
            ),
        }
    }

    fn step(&self, x: Tensor<2>, h: Tensor<2>, c: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let gates = self.input.forward(x) + self.recurrent.forward(h);
        let mut g = gates.chunk(4, 1).into_iter();
        let (Some(i), Some(f), Some(cand), Some(o)) = (g.next(), g.next(), g.next(), g.next())
        else {
            unreachable!("chunk(4) of a 4H-wide tensor gives four parts")
        };
        let c = sigmoid(f) * c + sigmoid(i) * cand.tanh();
        let h = sigmoid(o) * c.clone().tanh();
        (h, c)
    }
}

/// The network: embeddings, encoder and decoder cells, output head.
#[derive(Module, Debug)]
struct Seq2Seq {
    encoder_embed: Linear,
    encoder: Cell,
    decoder_embed: Linear,
    decoder: Cell,
    head: Linear,
}

impl Seq2Seq {
    fn new(arch: Architecture, seed: u64, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (e, h) = (arch.embed, arch.hidden);
        let k2 = 1.0 / 2.0f64.sqrt();
        let encoder_embed = linear(
            uniform(&mut rng, 2 * e, k2),
            [2, e],
            Some(uniform(&mut rng, e, k2)),
            device,
        );
        let encoder = Cell::new(e, h, &mut rng, device);
        let decoder_embed = linear(
            uniform(&mut rng, 2 * e, k2),
            [2, e],
            Some(uniform(&mut rng, e, k2)),
            device,
        );
        let decoder = Cell::new(e, h, &mut rng, device);
        // a small head: the untrained model is close to constant velocity
        let kh = 0.01 / (h as f64).sqrt();
        let head = linear(
            uniform(&mut rng, h * 2, kh),
            [h, 2],
            Some(vec![0.0; 2]),
            device,
        );
        Seq2Seq {
            encoder_embed,
            encoder,
            decoder_embed,
            decoder,
            head,
        }
    }

    fn hidden(&self) -> usize {
        self.encoder.recurrent.weight.val().dims()[0]
    }

    /// `disp`: `[B, T, 2]` observed displacements; returns `[B, K, 2]` positions relative to
    /// the last observed one.
    fn forward(&self, disp: Tensor<3>, horizon: usize) -> Tensor<3> {
        let [b, t, _] = disp.dims();
        let device = disp.device();
        let hd = self.hidden();
        let mut h = Tensor::<2>::zeros([b, hd], &device);
        let mut c = Tensor::<2>::zeros([b, hd], &device);
        let mut u = Tensor::<2>::zeros([b, 2], &device);
        for k in 0..t {
            let x: Tensor<2> = disp.clone().narrow(1, k, 1).reshape([b, 2]);
            let e = relu(self.encoder_embed.forward(x.clone()));
            (h, c) = self.encoder.step(e, h, c);
            u = x;
        }
        let mut pos = Tensor::<2>::zeros([b, 2], &device);
        let mut out = Vec::with_capacity(horizon);
        for _ in 0..horizon {
            let e = relu(self.decoder_embed.forward(u.clone()));
            (h, c) = self.decoder.step(e, h, c);
            u = u + self.head.forward(h.clone());
            pos = pos + u.clone();
            out.push(pos.clone());
        }
        Tensor::stack(out, 1)
    }
}

fn uniform(rng: &mut ChaCha8Rng, n: usize, k: f64) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-k..k) as f32).collect()
}

fn linear(weight: Vec<f32>, shape: [usize; 2], bias: Option<Vec<f32>>, device: &Device) -> Linear {
    let d_out = shape[1];
    Linear {
        weight: Param::from_tensor(Tensor::from_data(TensorData::new(weight, shape), device)),
        bias: bias
            .map(|b| Param::from_tensor(Tensor::from_data(TensorData::new(b, [d_out]), device))),
    }
}

/// Sizes of the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Architecture {
    /// LSTM hidden size.
    pub hidden: usize,
    /// Size of the displacement embedding fed to the LSTMs.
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

/// How to train.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainConfig {
    /// Network sizes.
    pub architecture: Architecture,
    /// Adam steps.
    pub steps: usize,
    /// Samples per step (drawn with replacement).
    pub batch: usize,
    /// Initial learning rate; it decays along a cosine to `final_learning_rate`.
    pub learning_rate: f64,
    /// Learning rate at the last step.
    pub final_learning_rate: f64,
    /// Clip the gradient norm to this value.
    pub gradient_clip: f32,
    /// Rotate every training sample by a uniform random angle.
    pub rotate: bool,
    /// Seed of the initial weights, the batches and the rotations.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            architecture: Architecture::default(),
            steps: 3000,
            batch: 64,
            learning_rate: 3e-3,
            final_learning_rate: 1e-4,
            gradient_clip: 1.0,
            rotate: true,
            seed: 0,
        }
    }
}

/// What a model file says about itself (the safetensors metadata).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ModelInfo {
    /// Every `cpnav.*` metadata entry, e.g. `cpnav.held_out = eth`, `cpnav.seed = 1`.
    pub entries: HashMap<String, String>,
}

/// A Seq2Seq LSTM ready to predict (on `Device::flex()`, no autodiff).
#[derive(Debug, Clone)]
pub struct LstmPredictor {
    model: Seq2Seq,
    device: Device,
    architecture: Architecture,
    info: ModelInfo,
}

/// One training batch as flat `f32` data: displacements `[B, T, 2]`, targets `[B, K, 2]`.
fn batch_data(samples: &[&Sample], rotations: &[f64]) -> (Vec<f32>, Vec<f32>) {
    let mut disp = Vec::new();
    let mut target = Vec::new();
    for (s, &theta) in samples.iter().zip(rotations) {
        let (sn, cs) = theta.sin_cos();
        let rot = |v: [f64; 2]| [cs * v[0] - sn * v[1], sn * v[0] + cs * v[1]];
        for w in s.observed.windows(2) {
            let d = rot([w[1][0] - w[0][0], w[1][1] - w[0][1]]);
            disp.extend([d[0] as f32, d[1] as f32]);
        }
        let last = s.observed[s.observed.len() - 1];
        for p in &s.future {
            let d = rot([p[0] - last[0], p[1] - last[1]]);
            target.extend([d[0] as f32, d[1] as f32]);
        }
    }
    (disp, target)
}

/// Trains a Seq2Seq LSTM on `samples` (all with the same observed and future lengths).
/// `progress(step, loss)` is called after every step with the batch loss (m^2) every 25 steps
/// and `NaN` otherwise (reading the loss costs a synchronisation).
///
/// # Errors
/// [`PredictError::Options`] for no samples, fewer than 2 observed positions, uneven samples, a
/// zero batch or step count, or a loss that becomes non-finite.
pub fn train(
    samples: &[Sample],
    config: &TrainConfig,
    mut progress: impl FnMut(usize, f64),
) -> Result<LstmPredictor> {
    let first = samples
        .first()
        .ok_or_else(|| PredictError::Options("no training samples".into()))?;
    let (n_obs, k) = (first.observed.len(), first.future.len());
    if n_obs < 2 || k == 0 {
        return Err(PredictError::Options(
            "training needs >= 2 observed and >= 1 future positions".into(),
        ));
    }
    if samples
        .iter()
        .any(|s| s.observed.len() != n_obs || s.future.len() != k)
    {
        return Err(PredictError::Options(
            "training samples have different lengths".into(),
        ));
    }
    if config.batch == 0
        || config.steps == 0
        || config.architecture.hidden == 0
        || config.architecture.embed == 0
    {
        return Err(PredictError::Options(
            "batch, steps, hidden and embed must be >= 1".into(),
        ));
    }
    let device = Device::flex().autodiff();
    let mut model = Seq2Seq::new(config.architecture, config.seed, &device);
    let mut optim = AdamConfig::new()
        .with_epsilon(1e-8)
        .with_grad_clipping(Some(burn::grad_clipping::GradientClippingConfig::Norm(
            config.gradient_clip,
        )))
        .init();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x5eed_ba7c);
    let b = config.batch;
    for step in 0..config.steps {
        let picked: Vec<&Sample> = (0..b)
            .map(|_| &samples[rng.random_range(0..samples.len())])
            .collect();
        let rotations: Vec<f64> = (0..b)
            .map(|_| {
                if config.rotate {
                    rng.random_range(0.0..std::f64::consts::TAU)
                } else {
                    0.0
                }
            })
            .collect();
        let (disp, target) = batch_data(&picked, &rotations);
        let disp = Tensor::<3>::from_data(TensorData::new(disp, [b, n_obs - 1, 2]), &device);
        let target = Tensor::<3>::from_data(TensorData::new(target, [b, k, 2]), &device);
        let pred = model.forward(disp, k);
        let loss = (pred - target).powi_scalar(2).mean();
        let report = step % 25 == 0 || step + 1 == config.steps;
        let loss_value = if report {
            f64::from(loss.clone().into_scalar::<f32>())
        } else {
            f64::NAN
        };
        if report && !loss_value.is_finite() {
            return Err(PredictError::Options(format!(
                "training loss became {loss_value} at step {step}"
            )));
        }
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let frac = step as f64 / (config.steps.max(2) - 1) as f64;
        let lr = config.final_learning_rate
            + 0.5
                * (config.learning_rate - config.final_learning_rate)
                * (1.0 + (std::f64::consts::PI * frac).cos());
        model = optim.step(lr, model, grads);
        progress(step, loss_value);
    }
    let mut info = ModelInfo::default();
    let cfg = serde_json::to_string(config).map_err(|e| PredictError::Options(e.to_string()))?;
    info.entries.insert("cpnav.train_config".into(), cfg);
    info.entries
        .insert("cpnav.observe".into(), n_obs.to_string());
    info.entries.insert("cpnav.horizon".into(), k.to_string());
    info.entries
        .insert("cpnav.training_samples".into(), samples.len().to_string());
    let plain = Device::flex();
    Ok(LstmPredictor {
        model: model.valid().to_device(&plain),
        device: plain,
        architecture: config.architecture,
        info,
    })
}

fn model_error(file: &Path, message: impl std::fmt::Display) -> PredictError {
    PredictError::Model {
        file: file.to_path_buf(),
        message: message.to_string(),
    }
}

impl LstmPredictor {
    /// An untrained network (weights from `seed`): it predicts almost constant velocity.
    pub fn untrained(architecture: Architecture, seed: u64) -> Self {
        let device = Device::flex();
        LstmPredictor {
            model: Seq2Seq::new(architecture, seed, &device),
            device,
            architecture,
            info: ModelInfo::default(),
        }
    }

    /// The network sizes.
    pub fn architecture(&self) -> Architecture {
        self.architecture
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

    /// Number of trainable parameters.
    pub fn num_params(&self) -> usize {
        self.model.num_params()
    }

    fn store(&self, store: SafetensorsStore) -> SafetensorsStore {
        let mut store = store
            .metadata("cpnav.hidden", self.architecture.hidden.to_string())
            .metadata("cpnav.embed", self.architecture.embed.to_string());
        let mut keys: Vec<_> = self.info.entries.iter().collect();
        keys.sort();
        for (k, v) in keys {
            store = store.metadata(k.clone(), v.clone());
        }
        store
    }

    /// Saves the weights and metadata as safetensors (overwrites `path`).
    ///
    /// # Errors
    /// [`PredictError::Model`] naming the file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let mut store = self.store(SafetensorsStore::from_file(path.to_path_buf()).overwrite(true));
        self.model
            .save_into(&mut store)
            .map_err(|e| model_error(path, e))
    }

    /// The safetensors bytes of the weights and metadata.
    ///
    /// # Errors
    /// [`PredictError::Model`].
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mem = Path::new("<memory>");
        let mut store = self.store(SafetensorsStore::from_bytes(None));
        self.model
            .save_into(&mut store)
            .map_err(|e| model_error(mem, e))?;
        store.get_bytes().map_err(|e| model_error(mem, e))
    }

    /// Every weight tensor by its path in the network (`encoder.input.weight`, ...), as
    /// stored: the comparison key for bit-exact round trips (the file's header order is not
    /// fixed, so compare these, not the bytes).
    ///
    /// # Errors
    /// [`PredictError::Model`].
    pub fn parameters(&self) -> Result<std::collections::BTreeMap<String, Vec<f32>>> {
        let bytes = self.to_bytes()?;
        tensors_of(&bytes).map_err(|m| model_error(Path::new("<memory>"), m))
    }

    /// Loads a model saved by [`LstmPredictor::save`].
    ///
    /// # Errors
    /// [`PredictError::Io`] if it cannot be read; [`PredictError::Model`] naming the file when
    /// it is not safetensors, lacks the architecture metadata or a tensor, or has tensors of
    /// other shapes.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| PredictError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(bytes, path)
    }

    /// Loads a model from safetensors bytes; `label` names it in errors.
    ///
    /// # Errors
    /// As [`LstmPredictor::load`].
    pub fn from_bytes(bytes: Vec<u8>, label: impl AsRef<Path>) -> Result<Self> {
        let label: PathBuf = label.as_ref().to_path_buf();
        let meta = read_metadata(&bytes).map_err(|m| model_error(&label, m))?;
        let get = |k: &str| -> Result<usize> {
            meta.get(k)
                .and_then(|v| v.parse::<usize>().ok())
                .filter(|&v| (1..=4096).contains(&v))
                .ok_or_else(|| {
                    model_error(&label, format!("metadata {k} missing or not in 1..=4096"))
                })
        };
        let architecture = Architecture {
            hidden: get("cpnav.hidden")?,
            embed: get("cpnav.embed")?,
        };
        let device = Device::flex();
        let mut model = Seq2Seq::new(architecture, 0, &device);
        let mut store = SafetensorsStore::from_bytes(Some(bytes));
        let result = model
            .load_from(&mut store)
            .map_err(|e| model_error(&label, e))?;
        if !result.is_success() || !result.missing.is_empty() || !result.unused.is_empty() {
            return Err(model_error(
                &label,
                format!(
                    "weights do not fit the network (missing {:?}, unused {:?}, errors {:?})",
                    result.missing, result.unused, result.errors
                ),
            ));
        }
        let info = ModelInfo {
            entries: meta
                .into_iter()
                .filter(|(k, _)| {
                    k.starts_with("cpnav.") && k != "cpnav.hidden" && k != "cpnav.embed"
                })
                .collect(),
        };
        Ok(LstmPredictor {
            model,
            device,
            architecture,
            info,
        })
    }

    fn predict_same_length(
        &self,
        observed: &[&Vec<Point2>],
        horizon: usize,
    ) -> Result<Vec<Vec<Point2>>> {
        let b = observed.len();
        let n = observed[0].len();
        let mut disp = Vec::with_capacity(b * (n - 1) * 2);
        for o in observed {
            for w in o.windows(2) {
                disp.extend([(w[1][0] - w[0][0]) as f32, (w[1][1] - w[0][1]) as f32]);
            }
        }
        let x = Tensor::<3>::from_data(TensorData::new(disp, [b, n - 1, 2]), &self.device);
        let out = self.model.forward(x, horizon).into_data();
        let flat: Vec<f32> = out
            .try_to_vec()
            .map_err(|e| PredictError::BadOutput(format!("reading the network output: {e:?}")))?;
        Ok(observed
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let last = o[n - 1];
                (0..horizon)
                    .map(|t| {
                        let j = (i * horizon + t) * 2;
                        [
                            last[0] + f64::from(flat[j]),
                            last[1] + f64::from(flat[j + 1]),
                        ]
                    })
                    .collect()
            })
            .collect())
    }
}

/// The header length and JSON of a safetensors file.
fn header_of(bytes: &[u8]) -> std::result::Result<(usize, serde_json::Value), String> {
    let len_bytes: [u8; 8] = bytes
        .get(..8)
        .and_then(|s| s.try_into().ok())
        .ok_or("not a safetensors file (shorter than 8 bytes)")?;
    let len =
        usize::try_from(u64::from_le_bytes(len_bytes)).map_err(|_| "header length overflows")?;
    let header = bytes
        .get(8..8usize.saturating_add(len))
        .ok_or("not a safetensors file (truncated header)")?;
    let value = serde_json::from_slice(header)
        .map_err(|e| format!("not a safetensors file: header is not JSON ({e})"))?;
    Ok((len, value))
}

/// The F32 tensors of a safetensors file by name.
fn tensors_of(
    bytes: &[u8],
) -> std::result::Result<std::collections::BTreeMap<String, Vec<f32>>, String> {
    let (len, header) = header_of(bytes)?;
    let data = &bytes[8 + len..];
    let map = header.as_object().ok_or("header is not an object")?;
    let mut out = std::collections::BTreeMap::new();
    for (name, t) in map.iter().filter(|(k, _)| k.as_str() != "__metadata__") {
        let off = t
            .get("data_offsets")
            .and_then(serde_json::Value::as_array)
            .and_then(|a| {
                Some((
                    usize::try_from(a.first()?.as_u64()?).ok()?,
                    usize::try_from(a.get(1)?.as_u64()?).ok()?,
                ))
            })
            .ok_or_else(|| format!("tensor {name}: no data_offsets"))?;
        let raw = data
            .get(off.0..off.1)
            .ok_or_else(|| format!("tensor {name}: offsets out of range"))?;
        let v = raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        out.insert(name.clone(), v);
    }
    Ok(out)
}

/// Reads the `__metadata__` map of a safetensors header.
fn read_metadata(bytes: &[u8]) -> std::result::Result<HashMap<String, String>, String> {
    let (_, value) = header_of(bytes)?;
    let meta = value
        .get("__metadata__")
        .and_then(serde_json::Value::as_object)
        .ok_or("no __metadata__ in the safetensors header")?;
    Ok(meta
        .iter()
        .filter_map(|(k, v)| v.as_str().map(|s| (k.clone(), s.to_string())))
        .collect())
}

impl Predictor for LstmPredictor {
    fn predict(&self, observed: &[Point2], horizon: usize) -> Result<Vec<Point2>> {
        let mut out = self.predict_batch(&[observed.to_vec()], horizon)?;
        out.pop()
            .ok_or_else(|| PredictError::BadOutput("empty batch".into()))
    }

    fn predict_batch(&self, observed: &[Vec<Point2>], horizon: usize) -> Result<Vec<Vec<Point2>>> {
        for o in observed {
            check_input(o, 2, horizon)?;
        }
        let mut out: Vec<Vec<Point2>> = vec![Vec::new(); observed.len()];
        // one forward pass per history length (usually one)
        let mut by_len: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
        for (i, o) in observed.iter().enumerate() {
            by_len.entry(o.len()).or_default().push(i);
        }
        for idx in by_len.values() {
            let group: Vec<&Vec<Point2>> = idx.iter().map(|&i| &observed[i]).collect();
            for (&i, p) in idx.iter().zip(self.predict_same_length(&group, horizon)?) {
                out[i] = p;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predictor::ConstantVelocity;

    fn arc_samples() -> Vec<Sample> {
        // pedestrians walking on circles of different radii: not constant velocity
        (0..8)
            .map(|j| {
                let r = 3.0 + j as f64;
                let w = 0.4 / r;
                let p = |t: usize| {
                    let a = w * t as f64 + j as f64;
                    [r * a.cos(), r * a.sin()]
                };
                Sample {
                    frame: 0,
                    ped: j,
                    observed: (0..8).map(p).collect(),
                    future: (8..20).map(p).collect(),
                }
            })
            .collect()
    }

    #[test]
    fn untrained_model_is_near_constant_velocity() {
        let m = LstmPredictor::untrained(
            Architecture {
                hidden: 8,
                embed: 4,
            },
            1,
        );
        let s = &arc_samples()[0];
        let a = m.predict(&s.observed, 12).unwrap();
        let b = ConstantVelocity.predict(&s.observed, 12).unwrap();
        for (p, q) in a.iter().zip(&b) {
            assert!((p[0] - q[0]).hypot(p[1] - q[1]) < 0.05, "{p:?} {q:?}");
        }
        assert!(m.predict(&s.observed[..1], 12).is_err());
    }

    #[test]
    fn overfits_a_tiny_set_and_round_trips_bit_exactly() {
        let s = arc_samples();
        let config = TrainConfig {
            architecture: Architecture {
                hidden: 16,
                embed: 8,
            },
            steps: 150,
            batch: 8,
            learning_rate: 1e-2,
            final_learning_rate: 1e-3,
            rotate: false,
            seed: 7,
            ..TrainConfig::default()
        };
        let mut losses = Vec::new();
        let m = train(&s, &config, |_, l| {
            if l.is_finite() {
                losses.push(l)
            }
        })
        .unwrap();
        let cv = crate::pipeline::evaluate(&s, &ConstantVelocity).unwrap();
        let lstm = crate::pipeline::evaluate(&s, &m).unwrap();
        assert!(lstm.ade < 0.5 * cv.ade, "lstm {} cv {}", lstm.ade, cv.ade);
        assert!(losses.last().unwrap() < &(0.2 * losses[0]), "{losses:?}");

        // same seed, same model
        let again = train(&s, &config, |_, _| ()).unwrap();
        let obs: Vec<Vec<Point2>> = s.iter().map(|x| x.observed.clone()).collect();
        let bits = |p: &Vec<Vec<Point2>>| {
            p.iter()
                .flatten()
                .flat_map(|q| [q[0].to_bits(), q[1].to_bits()])
                .collect::<Vec<_>>()
        };
        assert_eq!(
            bits(&m.predict_batch(&obs, 12).unwrap()),
            bits(&again.predict_batch(&obs, 12).unwrap()),
            "training is deterministic"
        );
        assert!(m.parameters().unwrap() == again.parameters().unwrap());

        let dir = std::env::temp_dir().join(format!("cpnav-lstm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("m.safetensors");
        m.save(&file).unwrap();
        let back = LstmPredictor::load(&file).unwrap();
        assert_eq!(back.architecture(), m.architecture());
        let (pa, pb) = (m.parameters().unwrap(), back.parameters().unwrap());
        assert_eq!(pa.len(), 12);
        let weight_bits = |p: &std::collections::BTreeMap<String, Vec<f32>>| {
            p.iter()
                .map(|(k, v)| (k.clone(), v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()))
                .collect::<Vec<_>>()
        };
        assert!(
            weight_bits(&pa) == weight_bits(&pb),
            "weights differ after the round trip"
        );
        assert_eq!(
            back.info().entries.get("cpnav.observe").map(String::as_str),
            Some("8")
        );
        let p1 = m.predict_batch(&obs, 12).unwrap();
        let p2 = back.predict_batch(&obs, 12).unwrap();
        assert_eq!(bits(&p1), bits(&p2));
        std::fs::write(dir.join("bad.safetensors"), b"not a model").unwrap();
        assert!(matches!(
            LstmPredictor::load(dir.join("bad.safetensors")),
            Err(PredictError::Model { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
