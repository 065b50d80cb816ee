name: "my cache"
preset: naive
