# Parameters of `ros2 run dtwm_ros predictor --ros-args --params-file config/predictor.yaml`.
# Installed to share/dtwm_ros/config/. Every value here is the node's default.
/**:
  ros__parameters:
    checkpoint: ""              # empty = the bundled tiny default (dtwm_model/default)
    transformer_path: ""        # full model: Wan2.2-Fun-5B-InP original-format folder
    vae_path: ""                # full model: Wan2.2_VAE.pth
    text_encoder_path: ""       # full model: umt5-xxl folder (tokenizer + encoder)
    device: cpu                 # cpu, cuda, cuda:N
    model_process: true         # the model in a process of its own (false: a thread of the node's)
    sampler: teacher            # teacher, student (distilled few-step, student.safetensors) or
                                # paper (30 steps, guidance 6.0: one parameter away)
    # Sampler parameters default to the checkpoint's own sampler config (the full preset: the
    # paper's 30 steps, guidance 6.0, footprint 3.0, lambda 1.0; the bundled tiny model uses
    # guidance 1.0). Uncomment to override:
    # num_inference_steps: 30
    # guidance_scale: 6.0
    # footprint_sigma: 3.0      # token cells; the paper trains at 1.8 and evaluates at 3.0
    # tactile_scale: 1.0        # the paper's lambda; 0: no touch anywhere (pathway off, vision-only hand head)
    # world_model: full         # full, motion (motion forecast alone, no transformer) or held (frame K)
    observe_frames: 13
    predict_frames: 36
    sync_tolerance: 0.0         # s; 0 = half the observed frame period
    prediction_period: 1.0      # s of stamp time between prediction starts
    task: ""                    # fallback when nothing is published on `task`
    camera_qos: parameters      # parameters (the two below) or sensor_data (best effort, keep last 5)
    camera_reliability: reliable   # reliable or best_effort (see README: cameras)
    camera_depth: 5             # camera keep-last depth
    camera_transport: raw       # raw (camera/image_raw) or compressed (camera/image_raw/compressed, jpeg/png)
    seed: 0
    autostart: true             # configure + activate at start (false: wait for ~/change_state)
    frames_mode: burst          # burst (planners) or paced (one camera period apart, viewers)
    frames_size: checkpoint     # checkpoint (144x192 for the bundled model), model (96x128), camera or HxW
    clean_period: 5.0           # s of clean input after which a WARN returns to OK
    input_timeout: 1.0          # s without a message after which a stream is reported silent
    num_samples: 1              # samples per window; above 1 the spread is published
    self_evaluation: true       # score each prediction against the frames that follow (dtwm/self_evaluation)
    self_evaluation_window: 30.0   # s of stamp time the running self-evaluation figures cover
    self_evaluation_max_pending: 4 # predictions waiting for their frames at most
    self_evaluation_cpu_share: 0.15  # most of a core the scoring takes; the rest is skipped (dropped/budget)
