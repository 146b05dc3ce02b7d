"""The paper's networks: LSTM and window models trained as denoising autoencoders."""
