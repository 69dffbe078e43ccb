  .equ A, B
 .equ B, 1
 halt
