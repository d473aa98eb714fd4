    <root BTCPP_format="4">
      <BehaviorTree>
        <NodeWithVectorPorts input="1.0;2.0;3.0"/>
      </BehaviorTree>
    </root>
  
