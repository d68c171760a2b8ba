# make demo = python scripts/demo.py: the main job on the embedded synthetic default.
# Generates suite=demo (urban 80, garden 81, corridor 82) when missing, then runs the full system
# and the baselines with the shipped checkpoints and prints Tables I-IV (scripts/make_tables.py)
# plus the denoising evaluation (before/after PNGs).
dataset_root: datasets/synthetic
sequences: ["80"]        # the urban demo sequence; ["80", "81", "82"] for all three scenes (~3x longer)
out_dir: outputs/demo
checkpoints: [checkpoints/denoise_net.pt, checkpoints/lc_net.pt]
# Denoise-Net loss ablations (python train.py denoise -m experiment=ablation loss=...): within the
# time budget the demo evaluates them on denoising quality (step 3) and leaves their SLAM rows of
# Table III to `python scripts/make_tables.py` (skipped here).
ablations:
  abl_no_geo: checkpoints/ablations/denoise_no_geo.pt
  abl_no_rep: checkpoints/ablations/denoise_no_rep.pt
  abl_no_normal: checkpoints/ablations/denoise_no_normal.pt
  abl_no_outlier: checkpoints/ablations/denoise_no_outlier.pt
  abl_full: checkpoints/ablations/denoise_full.pt
threads: 2

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
