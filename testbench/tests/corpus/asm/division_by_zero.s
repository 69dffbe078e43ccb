  .equ X, 1/0
 halt
