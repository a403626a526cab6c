//! Training the Seq2Seq LSTM with burn 0.22 (flex backend, CPU), and burn's own forward pass
//! as the reference that the faer inference is tested against (feature `train`).
//!
//! The burn network has the same parameter names and layout as the faer one (a linear layer
//! is `x W + b` with `W` stored `[d_in, d_out]`), starts from the same initial weights
//! ([`super::Network::init`]) and hands its trained weights back as an [`LstmPredictor`].

use super::{Architecture, Cell as FaerCell, Dense, LstmPredictor, ModelInfo, Network};
use crate::error::{PredictError, Result};
use crate::pipeline::Sample;
use crate::predictor::{Predictor, check_input, check_output};
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::{Device, Tensor, TensorData};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use burn::tensor::activation::{relu, sigmoid};
use cpnav_conformal::Point2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use std::path::Path;

/// One LSTM cell with fused gates: `[i f g o] = W_x x + W_h h + b`.
#[derive(Module, Debug)]
struct Cell {
    input: Linear,
    recurrent: Linear,
}

impl Cell {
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

fn linear(weight: &[f32], shape: [usize; 2], bias: Option<&[f32]>, device: &Device) -> Linear {
    let d_out = shape[1];
    Linear {
        weight: Param::from_tensor(Tensor::from_data(
            TensorData::new(weight.to_vec(), shape),
            device,
        )),
        bias: bias.map(|b| {
            Param::from_tensor(Tensor::from_data(
                TensorData::new(b.to_vec(), [d_out]),
                device,
            ))
        }),
    }
}

fn values<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>> {
    t.into_data()
        .try_to_vec::<f32>()
        .map_err(|e| PredictError::Options(format!("reading a burn tensor: {e:?}")))
}

impl Seq2Seq {
    /// The burn network holding `net`'s weights.
    fn from_network(net: &Network, device: &Device) -> Self {
        let (e, h) = (net.arch.embed, net.arch.hidden);
        let dense = |d: &Dense| linear(&d.weight, [d.d_in, d.d_out], Some(&d.bias), device);
        let cell = |c: &FaerCell| Cell {
            input: linear(&c.input, [e, 4 * h], Some(&c.bias), device),
            recurrent: linear(&c.recurrent, [h, 4 * h], None, device),
        };
        Seq2Seq {
            encoder_embed: dense(&net.encoder_embed),
            encoder: cell(&net.encoder),
            decoder_embed: dense(&net.decoder_embed),
            decoder: cell(&net.decoder),
            head: dense(&net.head),
        }
    }

    /// The weights back in the faer layout.
    fn to_network(&self, arch: Architecture) -> Result<Network> {
        let (e, h) = (arch.embed, arch.hidden);
        let dense = |l: &Linear, d_in, d_out| -> Result<Dense> {
            Ok(Dense {
                d_in,
                d_out,
                weight: values(l.weight.val())?,
                bias: match &l.bias {
                    Some(b) => values(b.val())?,
                    None => vec![0.0; d_out],
                },
            })
        };
        let cell = |c: &Cell| -> Result<FaerCell> {
            let input = dense(&c.input, e, 4 * h)?;
            let recurrent = values(c.recurrent.weight.val())?;
            Ok(FaerCell::new(e, h, input.weight, recurrent, input.bias))
        };
        Ok(Network {
            arch,
            encoder_embed: dense(&self.encoder_embed, 2, e)?,
            encoder: cell(&self.encoder)?,
            decoder_embed: dense(&self.decoder_embed, 2, e)?,
            decoder: cell(&self.decoder)?,
            head: dense(&self.head, h, 2)?,
        })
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
/// zero batch or step count, or a loss that becomes non-finite; [`PredictError::Parameter`]
/// for a hidden or embedding size outside `1..=MAX_LAYER_SIZE` ([`Architecture::check`]).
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
    if config.batch == 0 || config.steps == 0 {
        return Err(PredictError::Options("batch and steps must be >= 1".into()));
    }
    config.architecture.check()?;
    let device = Device::flex().autodiff();
    let init = Network::init(config.architecture, config.seed);
    let mut model = Seq2Seq::from_network(&init, &device);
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
    let net = model.valid().to_network(config.architecture)?;
    Ok(LstmPredictor {
        net,
        info,
        parallel: true,
    })
}

/// burn's forward pass of a model file, loaded by burn's own safetensors store: the reference
/// implementation the faer [`LstmPredictor`] is tested against.
#[derive(Debug)]
pub struct BurnLstm {
    model: Seq2Seq,
    device: Device,
}

impl BurnLstm {
    /// Loads a model file with burn's `SafetensorsStore`.
    ///
    /// # Errors
    /// [`PredictError::Io`] if the file cannot be read; [`PredictError::Model`] if burn
    /// cannot load it into the network.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        // under the same cap as the faer loader (a model file is read whole)
        let bytes = super::read_model_file(path)?;
        // the architecture from the metadata (the faer loader validates it)
        let arch = LstmPredictor::from_bytes(&bytes, path)?.architecture();
        let device = Device::flex();
        let mut model = Seq2Seq::from_network(&Network::init(arch, 0), &device);
        let mut store = SafetensorsStore::from_bytes(Some(bytes));
        let result = model
            .load_from(&mut store)
            .map_err(|e| super::model_error(path, e))?;
        if !result.is_success() || !result.missing.is_empty() || !result.unused.is_empty() {
            return Err(super::model_error(
                path,
                format!(
                    "weights do not fit the network (missing {:?}, unused {:?}, errors {:?})",
                    result.missing, result.unused, result.errors
                ),
            ));
        }
        Ok(BurnLstm { model, device })
    }
}

impl Predictor for BurnLstm {
    fn predict(&self, observed: &[Point2], horizon: usize) -> Result<Vec<Point2>> {
        let mut out = self.predict_batch(&[observed.to_vec()], horizon)?;
        out.pop()
            .ok_or_else(|| PredictError::BadOutput("empty batch".into()))
    }

    fn predict_batch(&self, observed: &[Vec<Point2>], horizon: usize) -> Result<Vec<Vec<Point2>>> {
        let mut out = Vec::with_capacity(observed.len());
        for o in observed {
            check_input(o, 2, horizon)?;
        }
        let mut by_len: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
        for (i, o) in observed.iter().enumerate() {
            by_len.entry(o.len()).or_default().push(i);
        }
        out.resize(observed.len(), Vec::new());
        for idx in by_len.values() {
            let n = observed[idx[0]].len();
            let b = idx.len();
            let mut disp = Vec::with_capacity(b * (n - 1) * 2);
            for &i in idx {
                for w in observed[i].windows(2) {
                    disp.extend([(w[1][0] - w[0][0]) as f32, (w[1][1] - w[0][1]) as f32]);
                }
            }
            let x = Tensor::<3>::from_data(TensorData::new(disp, [b, n - 1, 2]), &self.device);
            let flat = values(self.model.forward(x, horizon))?;
            for (row, &i) in idx.iter().enumerate() {
                let last = observed[i][n - 1];
                let p: Vec<Point2> = (0..horizon)
                    .map(|t| {
                        let j = (row * horizon + t) * 2;
                        [
                            last[0] + f64::from(flat[j]),
                            last[1] + f64::from(flat[j + 1]),
                        ]
                    })
                    .collect();
                check_output(&p, horizon)?;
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
    fn overfits_a_tiny_set_deterministically_and_loads_in_faer_and_burn() {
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
        // same seed, same model, bit for bit
        let again = train(&s, &config, |_, _| ()).unwrap();
        assert_eq!(m, again, "training is deterministic");
        // the written file loads in faer unchanged and in burn's own store
        let dir = std::env::temp_dir().join(format!("cpnav-train-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("m.safetensors");
        m.save(&file).unwrap();
        assert_eq!(LstmPredictor::load(&file).unwrap(), m);
        let burn = BurnLstm::load(&file).unwrap();
        let obs: Vec<Vec<Point2>> = s.iter().map(|x| x.observed.clone()).collect();
        let a = m.predict_batch(&obs, 12).unwrap();
        let b = burn.predict_batch(&obs, 12).unwrap();
        for (p, q) in a.iter().flatten().zip(b.iter().flatten()) {
            assert!(
                (p[0] - q[0]).abs() < 1e-5 && (p[1] - q[1]).abs() < 1e-5,
                "{p:?} {q:?}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
