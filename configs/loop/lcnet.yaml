# LC-Net (dlc.loop.lcnet): descriptor kNN shortlist, re-ranked by the pair head.
# Score = overlap probability; yaw = the head's circular soft-argmax.
_target_: dlc.loop.lcnet.LCNetDetector
_partial_: true            # a factory: the SLAM stage / evaluation call it with sensor=
checkpoint: checkpoints/lc_net.pt
narrow_fov_checkpoint: checkpoints/lc_net_narrow.pt  # for a horizontal FOV < 180 deg (dlc.loop.context)
projection: sensor        # sensor: this sensor's vertical FOV in the checkpoint's grid | checkpoint
rows: null                # null = the checkpoint's; another size is refused
cols: null
num_candidates: 10
min_time_gap_s: 30.0      # candidates are at least this many seconds older than the query
min_travelled_m: 8.0      # and at least this many metres back along the trajectory
heading_tolerance_deg: 45.0  # drop candidates whose yaw disagrees with the poses' heading
                             # change by more (degrees, dlc.loop.base) | null: off
min_points: 100
top_k: 3                  # candidates the SLAM loop verifies per query (evaluations score the
                          # top 1): on the real narrow-field folder 1 linked 1 of 4 revisits, 3
                          # linked 2; on the Livox validation 39 / 58 no false loop either way
context_m: auto           # auto: as the checkpoint was trained (dlc.loop.context); metres override
start_alone: false        # true: the first context_m metres' keyframes (short of context) are
                          # also described alone, and each query alone is matched to them. Off:
                          # on the Livox validation sequence 58 it proposed a look-alike first
                          # keyframe 10.6 m away that verification accepted; the drift gate's
                          # search finds the real folder's returns to its start without it
refine: true              # the top candidate moves to the keyframe nearest where registration
                          # puts the query, its score weighted by the alignment's
                          # distinctiveness (dlc.loop.refine) | auto: with context only | false
                          # | a mapping of CandidateRefiner fields, e.g. {min_distinctiveness: 0}
threads: null
device: auto              # auto: a GPU when torch sees one | cpu | cuda
