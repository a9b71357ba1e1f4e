# A Ray cluster on AWS for `prodvi sweep --address`, started with Ray's cluster launcher:
#
#   ray get-auth-token --generate          # this machine's token (~/.ray/auth_token), copied to every node below
#   ray up docs/ray_cluster_aws.yaml       # from the root of an sb3-prodvi checkout (file_mounts copies it)
#   # the sweep runs on the head (HOST:PORT needs a node of the cluster), in tmux so that it outlives the ssh session
#   ray exec docs/ray_cluster_aws.yaml --tmux \
#     'cd ~/sb3-prodvi && prodvi sweep --preset main --out s3://BUCKET/main --address "$(hostname -I | cut -d" " -f1):6379"'
#   ray attach docs/ray_cluster_aws.yaml --tmux   # to watch it; prodvi sweep --out s3://BUCKET/main --status from anywhere
#   ray down docs/ray_cluster_aws.yaml
#
# The nodes start Ray as the cluster walk of docs/experiments.rst does (token authentication, the head on 6379);
# tests/test_cluster_yaml.py checks that, and validates this file against Ray's own cluster-config schema. The nodes
# reach the bucket with the instance role below (no keys in this file or on the nodes). Edit the region,
# instance types, worker counts and the role's name; `ray up` asks before it creates anything.
cluster_name: prodvi-sweep
max_workers: 8
upscaling_speed: 1.0
idle_timeout_minutes: 10

provider:
  type: aws
  region: us-west-2
  cache_stopped_nodes: false

auth:
  ssh_user: ubuntu

available_node_types:
  head:
    resources: {CPU: 0}  # the head trains nothing: every run goes to a worker
    node_config:
      InstanceType: m5.large
      IamInstanceProfile: {Name: prodvi-sweep-s3}  # a role that may read and write the sweep's bucket
  worker:
    min_workers: 1
    max_workers: 8
    resources: {}
    node_config:
      InstanceType: c5.2xlarge  # 8 vCPUs: eight runs at --cpus-per-trial 1
      IamInstanceProfile: {Name: prodvi-sweep-s3}

head_node_type: head

file_mounts:
  ~/sb3-prodvi: .  # the checkout: its dependencies are installed on each node; the code itself the sweep ships
  ~/.ray/auth_token: ~/.ray/auth_token

setup_commands:
  # the versions the sweep records must match on every node (the sweep refuses a node that differs)
  - pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
  - pip install -e "$HOME/sb3-prodvi[sweep,cloud]"

head_start_ray_commands:
  - RAY_AUTH_MODE=token ray start --head --port=6379 --autoscaling-config=~/ray_bootstrap_config.yaml

worker_start_ray_commands:
  - RAY_AUTH_MODE=token ray start --address=$RAY_HEAD_IP:6379
