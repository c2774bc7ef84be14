//! The layer plan of a VGG conv stack as both networks run it: conv+ReLU layers by block, an
//! average pooling after each block, and the set of outputs whose Gram matrices enter the loss.

use crate::error::{Error, Result};
use crate::tables::TAPS;
use crate::weights::{ConvLayer, Preprocessing, Vgg};

/// One stage of the forward pass.
#[derive(Clone, Debug)]
pub enum Stage {
    /// Conv + ReLU at `level`, with weights packed for the engines.
    Conv { level: usize, conv: PackedConv },
    /// Average pooling from `level` to `level + 1`.
    Pool { level: usize, channels: usize },
}

/// A conv layer's weights in the two layouts the GEMMs want.
#[derive(Clone, Debug)]
pub struct PackedConv {
    pub cin: usize,
    pub cout: usize,
    /// Forward: `(TAPS·cin) × cout`, row `t·cin + i`, column `o` = `w[o, i, t]`.
    pub forward: Vec<f32>,
    /// Backward: `(TAPS·cout) × cin`, row `t·cout + o`, column `i` = `w[o, i, t]`.
    pub backward: Vec<f32>,
    pub bias: Vec<f32>,
}

impl PackedConv {
    pub fn pack(l: &ConvLayer) -> PackedConv {
        let (cin, cout) = (l.in_channels, l.out_channels);
        let mut forward = vec![0.0f32; TAPS * cin * cout];
        let mut backward = vec![0.0f32; TAPS * cin * cout];
        for o in 0..cout {
            for i in 0..cin {
                for t in 0..TAPS {
                    let w = l.weight[(o * cin + i) * TAPS + t];
                    forward[(t * cin + i) * cout + o] = w;
                    backward[(t * cout + o) * cin + i] = w;
                }
            }
        }
        PackedConv { cin, cout, forward, backward, bias: l.bias.clone() }
    }
}

/// The plan: stages in forward order, their names, and which ones the loss uses.
#[derive(Clone, Debug)]
pub struct Network {
    pub stages: Vec<Stage>,
    pub names: Vec<String>,
    pub preprocessing: Preprocessing,
    /// Indices into `stages` of the layers whose Grams enter the loss, ascending.
    pub chosen: Vec<usize>,
    /// Indices into `stages` of the content layers (style transfer), ascending; empty for plain
    /// synthesis. See [`Network::with_content`].
    pub content: Vec<usize>,
}

/// Which outputs enter the loss.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum LayerSet {
    /// Every conv and every pool output (the reference code's default).
    #[default]
    All,
    /// These names (`block1_conv1`, `block3_pool`, …).
    Named(Vec<String>),
}

impl Network {
    /// The plan of `vgg` with the given layer set. Unknown layer names are an input error on
    /// `what` (the option or file they came from).
    pub fn new(vgg: &Vgg, layers: &LayerSet, what: &str) -> Result<Network> {
        let mut stages = Vec::new();
        let mut names = Vec::new();
        let mut channels = 3usize;
        for (b, block) in vgg.blocks.iter().enumerate() {
            for l in block {
                if l.in_channels != channels
                    || l.weight.len() != l.out_channels * l.in_channels * TAPS
                    || l.bias.len() != l.out_channels
                {
                    return Err(Error::input(
                        what,
                        format!("layer {} has inconsistent shapes (expects {channels} input channels)", l.name),
                    ));
                }
                stages.push(Stage::Conv { level: b, conv: PackedConv::pack(l) });
                names.push(l.name.clone());
                channels = l.out_channels;
            }
            stages.push(Stage::Pool { level: b, channels });
            names.push(format!("block{}_pool", b + 1));
        }
        let chosen: Vec<usize> = match layers {
            LayerSet::All => (0..stages.len()).collect(),
            LayerSet::Named(want) => {
                let mut idx = Vec::new();
                for w in want {
                    match names.iter().position(|n| n == w) {
                        Some(i) => idx.push(i),
                        None => {
                            return Err(Error::input(
                                what,
                                format!("unknown layer {w:?} (layers: {})", names.join(", ")),
                            ))
                        }
                    }
                }
                idx.sort_unstable();
                idx.dedup();
                idx
            }
        };
        if chosen.is_empty() {
            return Err(Error::input(what, "no layers chosen for the loss"));
        }
        Ok(Network { stages, names, preprocessing: vgg.preprocessing, chosen, content: Vec::new() })
    }

    /// The same plan with content layers (style transfer): the outputs whose features enter
    /// the content term. Unknown names are an input error on `what`.
    pub fn with_content(mut self, layers: &[String], what: &str) -> Result<Network> {
        let mut idx = Vec::new();
        for w in layers {
            match self.names.iter().position(|n| n == w) {
                Some(i) => idx.push(i),
                None => return Err(Error::input(what, format!("unknown layer {w:?} (layers: {})", self.names.join(", ")))),
            }
        }
        if idx.is_empty() {
            return Err(Error::input(what, "no content layers chosen"));
        }
        idx.sort_unstable();
        idx.dedup();
        self.content = idx;
        Ok(self)
    }

    /// Stages the forward pass must run (up to the deepest chosen style or content layer).
    pub fn depth(&self) -> usize {
        self.chosen.iter().chain(&self.content).max().map_or(0, |&i| i + 1)
    }

    /// Levels the domain must provide for [`Network::depth`] stages.
    pub fn levels_needed(&self) -> usize {
        self.stages[..self.depth()]
            .iter()
            .map(|s| match s {
                Stage::Conv { level, .. } => level + 1,
                Stage::Pool { level, .. } => level + 2,
            })
            .max()
            .unwrap_or(1)
    }

    /// Names of the content layers, in the order of [`Network::content`].
    pub fn content_names(&self) -> Vec<String> {
        self.content.iter().map(|&i| self.names[i].clone()).collect()
    }

    /// Names of the chosen layers, in loss order.
    pub fn chosen_names(&self) -> Vec<String> {
        self.chosen.iter().map(|&i| self.names[i].clone()).collect()
    }

    /// Output channels of stage `i`.
    pub fn channels(&self, i: usize) -> usize {
        match &self.stages[i] {
            Stage::Conv { conv, .. } => conv.cout,
            Stage::Pool { channels, .. } => *channels,
        }
    }
}

/// RGB in [0,1] → network input, per location (3 channels).
pub fn preprocess(p: Preprocessing, rgb: &[f32], out: &mut [f32]) {
    let (scale, offset) = affine(p);
    for (o, i) in out.chunks_exact_mut(3).zip(rgb.chunks_exact(3)) {
        for ch in 0..3 {
            let src = match p {
                Preprocessing::CaffeBgr => i[2 - ch],
                Preprocessing::TorchRgb => i[ch],
            };
            o[ch] = src * scale[ch] + offset[ch];
        }
    }
}

/// The gradient through [`preprocess`]: from d/d(network input) to d/d(RGB).
pub fn preprocess_backward(p: Preprocessing, dinput: &[f32], drgb: &mut [f32]) {
    let (scale, _) = affine(p);
    for (o, i) in drgb.chunks_exact_mut(3).zip(dinput.chunks_exact(3)) {
        for ch in 0..3 {
            match p {
                Preprocessing::CaffeBgr => o[2 - ch] = i[ch] * scale[ch],
                Preprocessing::TorchRgb => o[ch] = i[ch] * scale[ch],
            }
        }
    }
}

/// Per network-input channel: input = src · scale + offset.
pub(crate) fn affine(p: Preprocessing) -> ([f32; 3], [f32; 3]) {
    match p {
        Preprocessing::CaffeBgr => ([255.0; 3], [-103.939, -116.779, -123.68]),
        Preprocessing::TorchRgb => {
            let (m, s) = ([0.485f32, 0.456, 0.406], [0.229f32, 0.224, 0.225]);
            ([1.0 / s[0], 1.0 / s[1], 1.0 / s[2]], [-m[0] / s[0], -m[1] / s[1], -m[2] / s[2]])
        }
    }
}
