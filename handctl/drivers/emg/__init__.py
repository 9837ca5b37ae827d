"""Serial ADC EMG behind a handctl bridge (``emg+serial``)."""
