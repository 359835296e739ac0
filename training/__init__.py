"""Training MD-Net (motion attributes + descriptors distilled from HardNet) and its HardNet teacher.

`config` names the configurations, `synthetic_source` renders labelled frames and view pairs, `data` prepares
training sets with teacher targets, `losses`/`schedule`/`augment` follow the paper, `trainer` runs the loop,
`teacher_train` trains HardNet, `evaluate` and `matching` score the result.
"""
