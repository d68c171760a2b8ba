# The paper-size Denoise-Net (16 + 16 neighbours, MLP 16-64-256, LSTM 128; 1.96 MFLOP per
# point) for the paper's tables; denoiser=dnet is its distilled real-time variant.
defaults:
  - dnet
  - _self_
checkpoint: ${oc.env:DLC_DNET_FULL_CKPT,checkpoints/denoise_net.pt}
