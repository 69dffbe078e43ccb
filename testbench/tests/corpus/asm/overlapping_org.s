  .org 0
 .word 1, 2, 3
 .org 1
 .word 4
 halt
