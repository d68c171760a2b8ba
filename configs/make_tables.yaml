# python scripts/make_tables.py                     (run what is missing, print Tables I-IV)
# python scripts/make_tables.py run=none format=latex      (read finished runs only, LaTeX)
# Every configuration runs once per sequence into runs_dir/<sequence>/<config>/ and each table
# cell records that directory (cells.json). Rows whose configuration cannot run (e.g. a missing
# ablation checkpoint) are reported as "n/a" with the reason.
dataset_root: datasets/synthetic
sequences: ["60", "70", "00", "02", "05", "08"]   # garden (case 1), corridor (case 2), urban
runs_dir: outputs/tables
run: missing          # missing: only configurations without a finished run of the same overrides,
                      # checkpoints, configs, code and data (dlc.eval.run_reuse) | all | none: reuse
                      # what is there
format: markdown      # markdown | latex
sensor: hdl64         # the sensor= group of every run (simulator sequences use their meta.yaml)
common_overrides: [progress=false]   # appended to every run
parallel: 1           # runs at once for the configurations outside Table I (their cells hold no
                      #   timing); Table I's, whose ms/frame is reported, always run alone
replay_odometry: true # run_slam configurations register each sequence once: Table I's save their
                      #   odometry (odometry.replay=record), the others replay it (=true)
skip: []              # configurations not to run now (their cells say so), e.g. [abl_no_geo];
                      #   NAME@SEQUENCE skips NAME on that sequence only, e.g. [kiss_slam@98]

# configuration name -> script (run_slam | run_baseline) + Hydra overrides
configs:
  ours_wo_loop:      {script: run_slam, overrides: [pipeline=full, denoiser=dnet, loop=none]}
  ours_wo_denoising: {script: run_slam, overrides: [pipeline=full, denoiser=none, loop=lcnet]}
  ours_full:         {script: run_slam, overrides: [pipeline=full, denoiser=dnet, loop=lcnet]}
  kiss_icp:          {script: run_baseline, overrides: [method=kiss_icp]}
  kiss_slam:         {script: run_baseline, overrides: [method=kiss_slam]}
  den_sor:           {script: run_slam, overrides: [pipeline=full, denoiser=sor, loop=lcnet]}
  den_ror:           {script: run_slam, overrides: [pipeline=full, denoiser=ror, loop=lcnet]}
  den_dror:          {script: run_slam, overrides: [pipeline=full, denoiser=dror, loop=lcnet]}
  den_dnet_full:     {script: run_slam, overrides: [pipeline=full, denoiser=dnet_full, loop=lcnet]}
  abl_no_geo:        {script: run_slam, requires: checkpoints/ablations/denoise_no_geo.pt,
                      overrides: [pipeline=full, denoiser=dnet, loop=lcnet,
                                  denoiser.checkpoint=checkpoints/ablations/denoise_no_geo.pt]}
  abl_no_rep:        {script: run_slam, requires: checkpoints/ablations/denoise_no_rep.pt,
                      overrides: [pipeline=full, denoiser=dnet, loop=lcnet,
                                  denoiser.checkpoint=checkpoints/ablations/denoise_no_rep.pt]}
  abl_no_normal:     {script: run_slam, requires: checkpoints/ablations/denoise_no_normal.pt,
                      overrides: [pipeline=full, denoiser=dnet, loop=lcnet,
                                  denoiser.checkpoint=checkpoints/ablations/denoise_no_normal.pt]}
  abl_no_outlier:    {script: run_slam, requires: checkpoints/ablations/denoise_no_outlier.pt,
                      overrides: [pipeline=full, denoiser=dnet, loop=lcnet,
                                  denoiser.checkpoint=checkpoints/ablations/denoise_no_outlier.pt]}

tables:
  I:    # localisation error and ms/frame
    Ours (w/o Loop): ours_wo_loop
    Ours (w/o Denoising): ours_wo_denoising
    Ours (Full): ours_full
    KISS-ICP: kiss_icp
    KISS-SLAM: kiss_slam
  II:   # loop closure success / failure (accepted false loops apart)
    Ours (w/o Denoising): ours_wo_denoising
    Ours (Full): ours_full
  III:  # denoisers and Denoise-Net loss ablations (all with loop=lcnet): ATE, t_err and the
        # quality of map.ply against the simulator's mesh.ply (dlc.eval.map_quality): the share
        # of map points > 0.3 m from it (noise) and the mean map-to-mesh distance; n/a on real data
    none: ours_wo_denoising
    SOR: den_sor
    ROR: den_ror
    DROR: den_dror
    D-Net (full loss, real-time): ours_full
    D-Net (full loss, paper size): den_dnet_full
    D-Net w/o L_Geo: abl_no_geo
    D-Net w/o L_R: abl_no_rep
    D-Net w/o L_N: abl_no_normal
    D-Net w/o outlier term: abl_no_outlier

# Table IV comes from the LC-Net evaluation: an existing run directory of
# scripts/eval_loop_closure.py (with table.md / results.json), or null to run it here.
loop_eval_dir: null
loop_eval_overrides: [dataset=synthetic, "sequences=[00,02,05,08]", "loops=[lcnet,scancontext]",
                      "denoisers=[none,dnet]"]
revisit:              # Table II ground truth (keyframes), as in the loop-closure evaluation
  max_distance_m: 4.0
  min_time_gap_s: 30.0
  tolerance_m: 4.0

out_dir: ${runs_dir}/summary
hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
