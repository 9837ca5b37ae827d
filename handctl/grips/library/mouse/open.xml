<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="mouse open">
  <Digit1 iState="2" iVelocity="297" iStartTime="0" iSendTime="644"/>
  <Digit3 iState="2" iVelocity="297" iStartTime="0" iSendTime="780"/>
  <Digit4 iState="2" iVelocity="297" iStartTime="0" iSendTime="630"/>
  <Digit5 iState="2" iVelocity="297" iStartTime="0" iSendTime="630"/>
</Pregrasp>
