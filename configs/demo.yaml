# make demo = python scripts/demo.py: the main job on the embedded synthetic default.
# Generates suite=demo (urban 80, garden 81, corridor 82) when missing, then runs the full system
# and the baselines with the shipped checkpoints and prints Tables I-IV (scripts/make_tables.py)
# plus the denoising evaluation (before/after PNGs).
dataset_root: datasets/synthetic
sequences: ["80"]        # the urban demo sequence; ["80", "81", "82"] for all three scenes (~3x longer)
out_dir: outputs/demo
checkpoints: [checkpoints/denoise_net.pt, checkpoints/lc_net.pt]
threads: 2

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
