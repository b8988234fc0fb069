# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-fault-free-120s
description: 120 s fault-free flight in moderate turbulence with sensor noise and model error (false-alarm check).
duration_s: 120.0
faults: []
