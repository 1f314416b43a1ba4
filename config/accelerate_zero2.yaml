# The paper's distributed setup (appendix "Model and training details", Distributed setup):
# 2 GPUs, one clip per GPU per step (effective batch 2), DeepSpeed ZeRO-2 with the optimizer
# states offloaded to the CPU, bf16. The DeepSpeed settings live in the JSON file next to this
# one (gradient_clipping there must equal TrainConfig.max_grad_norm, 1.0).
#
#   export NCCL_P2P_DISABLE=1 NCCL_IB_DISABLE=1   # the paper: no P2P / InfiniBand, all-reduce via host
#   accelerate launch --config_file config/accelerate_zero2.yaml -m dtwm_model.commands.train \
#       --config full --clips CLIPS --out runs/full --transformer Wan2.2-Fun-5B-InP/ \
#       --vae Wan2.2_VAE.pth --text-encoder umt5-xxl/
#
# Needs `pip install deepspeed` (not a dependency of the package: single-process runs never use it).
compute_environment: LOCAL_MACHINE
distributed_type: DEEPSPEED
deepspeed_config:
  deepspeed_config_file: config/deepspeed_zero2_offload.json
  zero3_init_flag: false
machine_rank: 0
main_training_function: main
num_machines: 1
num_processes: 2
rdzv_backend: static
same_network: true
use_cpu: false
