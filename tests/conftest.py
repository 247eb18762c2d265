import torch

# the machine is shared: small single-threaded tests are faster and steadier
torch.set_num_threads(1)
