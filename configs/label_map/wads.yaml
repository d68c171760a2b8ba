# WADS (Winter Adverse Driving dataSet), SemanticKITTI-style classes: 110 falling snow is the
# noise to remove. 111 accumulated snow is a real surface (like road 40, building 50, vegetation
# 70), as is 0 unlabelled: every class but 110 counts as real.
name: wads
noise: {110: falling snow}
