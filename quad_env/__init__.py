"""quad_env: Gymnasium environments for the AE352 quadrotor digital twin."""
