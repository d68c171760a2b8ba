# dlc.losses.DenoiseLoss: L_den = geo L_Geo + rep L_R + normal L_N + outlier BCE
# (+ distill: BCE against a teacher D-Net's soft outlier targets, with data.teacher).
_target_: dlc.losses.denoise.DenoiseLoss
weights: {geo: 5.0, rep: 0.01, normal: 0.1, outlier: 1.0, distill: 0.0}   # geo ~ metres: scaled up
rep_k: 4
rep_lambda: 400.0          # 1/m^2: exp(-lambda d^2) ~ 0.37 at 5 cm
geo_normalize: design      # design: normalisers as written in DESIGN.md | mean
geo_on_inliers: true
outlier_pos_weight: 2.0
distill_temperature: 1.0   # soft targets sigmoid(teacher logit / T)
