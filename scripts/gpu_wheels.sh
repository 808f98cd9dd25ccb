#!/usr/bin/env bash
# The wheels that the GPU scripts install on a machine which has JAX with CUDA (Python 3.12) but no MuJoCo:
# MuJoCo, its core library, MJX, pycma and the pure-Python packages they import that the machine lacks.
# Downloads them into .whl/ (git-ignored, ~21 MB; carry it with each GPU call; scripts/gpu_env.sh installs it).
#   bash scripts/gpu_wheels.sh
set -euo pipefail
platforms=""
for p in manylinux_2_28_x86_64 manylinux_2_27_x86_64 manylinux_2_17_x86_64 manylinux2014_x86_64 any; do
  platforms="$platforms --platform $p"
done
# the oldest versions pyproject.toml allows (mujoco 4.0.x with mujoco-mjx 3.17), the ones the tests validate
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp $platforms \
  -d .whl mujoco==4.0.1 mujoco-core==4.0.1 mujoco-mjx==3.17.0 cma glfw pyopengl trimesh
ls -l .whl
