leds:
- id: 1
  world: [1.828, 6.952, 2.7]
  diameter_m: 0.175
  code: '01011011'
  bit_rate_hz: 10000.0
- id: 2
  world: [19.05, 4.692, 2.7]
  diameter_m: 0.175
  code: '00000111'
  bit_rate_hz: 10000.0
- id: 3
  world: [10.0, 12.46, 2.7]
  diameter_m: 0.175
  code: '01010111'
  bit_rate_hz: 10000.0
