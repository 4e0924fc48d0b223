# A point of the arousal-valence plane, each in [-1, 1].
# NaN in both where there is none (no feature this chunk, a network not yet
# seeded).
float64 arousal
float64 valence
